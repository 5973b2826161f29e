//! §E2: normal impacts of a sphere on a plane, at the scene's default time
//! step (0.05 of min(T_R, t_c) at the impact speed).
//!
//! - Elastic Hertz over v0 = 0.01…10 m/s and two material pairs: h_max and
//!   t_c against the closed form (t_c with the exact constant 2.943275…,
//!   not the spec's rounded 2.9432), rebound speed against v0.
//! - Viscoelastic (eq. 1 with γn > 0) restitution e(v0) for two γn:
//!   clamped against the Müller–Pöschel Padé approximant and against the
//!   ODE solution `ode_restitution`; unclamped against the ODE only (the
//!   approximant is for the clamped force).
//!
//! Tolerances (docs/validation.md):
//! - h_max, t_c: 1e-3. At the default dt a contact takes ≥ 60 steps; the
//!   largest sampled overlap is below the true one by ≤ (π dt/t_c)²/8 ≈ 3e-4
//!   and the crossings are interpolated in free flight.
//! - rebound speed (elastic): 1e-4. Verlet conserves a shadow energy: the
//!   energy error after the contact is O((dt/t_c)²) ≈ 1e-4 at 60 steps.
//! - e against the ODE: 2e-3. The ODE is exact to ~1e-8 (RK4 with 3e5
//!   steps per contact), so the difference is the simulator's: damping is
//!   evaluated at the stage velocity (the half-step one in Verlet), an
//!   O(dt/t_c) error on the dissipated energy, ≈ 1e-3 at 60–300 steps.
//! - e against the Padé: 5e-3 + the same 2e-3: the approximant itself
//!   differs from the exact e by up to ~3e-3 over v* ≤ 1 (measured against
//!   the ODE, row `pade_vs_ode`), so it cannot check the simulator below that.

use serde_json::json;

use super::scenes::{self, Mat, GLASS};
use super::Row;
use crate::closed_form::restitution::{beta, ode_restitution, pade_restitution};

/// Steel (sphere of the second pair).
pub const STEEL: Mat = Mat {
    e: 210e9,
    nu: 0.3,
    rho: 7850.0,
};
/// Aluminium alloy (plane of the second pair).
pub const ALUMINIUM: Mat = Mat {
    e: 70e9,
    nu: 0.33,
    rho: 2700.0,
};

/// A sphere of `mat` (radius r) at a small gap above the plane (of
/// `wall`), falling at v0, no gravity, the given law parameters.
pub fn drop_scene(mat: Mat, wall: Option<Mat>, r: f64, v0: f64, contact: serde_json::Value) -> serde_json::Value {
    let p = scenes::particle([0.0, 0.0, r * 1.0002], r, [0.0, 0.0, -v0], [0.0, 0.0, 0.0]);
    scenes::scene(mat, Some(wall), vec![p], contact, [0.0, 0.0, 0.0])
}

/// Runs one impact; returns the measurement, the world's m*, R*, E*, and
/// the steps of the contact.
pub fn run_drop(v: &serde_json::Value, v0: f64) -> crate::Result<(scenes::Impact, f64, f64, f64, f64)> {
    let (built, mut st) = scenes::start(v)?;
    let mut world = built.world;
    let (m, r) = (world.particles.mass[0], world.particles.radius[0]);
    let wall_mat = world.walls[0].material;
    let e_star = world.e_star(world.particles.material[0], wall_mat);
    let flight = (world.particles.position[0].z - r) / v0;
    let (_, tc) = scenes::hertz_closed_form(m, r, e_star, v0);
    let imp = scenes::impact(&mut world, &mut st, false, flight + 20.0 * tc)?;
    Ok((imp, m, r, e_star, world.dt))
}

/// The rows of the elastic impact of scene `v` (a [`drop_scene`] at v0):
/// h_max and t_c against the closed form, rebound speed against v0.
pub fn elastic_rows(label: &str, v: &serde_json::Value, v0: f64) -> crate::Result<Vec<Row>> {
    let (imp, m, r, e_star, _) = run_drop(v, v0)?;
    let (h, tc) = scenes::hertz_closed_form(m, r, e_star, v0);
    Ok(vec![
        Row::rel(label, "h_max_m", imp.h_max, h, 1e-3),
        Row::rel(label, "t_c_s", imp.t_c, tc, 1e-3),
        Row::rel(label, "rebound_speed_m_per_s", imp.vn_out, v0, 1e-4),
    ])
}

fn elastic(rows: &mut Vec<Row>, pair: &str, mat: Mat, wall: Option<Mat>, r: f64, v0: f64) {
    let label = format!("impact/elastic,{pair},v0={v0}");
    let v = drop_scene(mat, wall, r, v0, json!({"gamma_n": 0.0}));
    match elastic_rows(&label, &v, v0) {
        Ok(mut r) => rows.append(&mut r),
        Err(e) => rows.push(Row::error(label, &e)),
    }
}

fn restitution(rows: &mut Vec<Row>, gamma_n: f64, v0: f64, clamp: bool) {
    let label = format!("impact/restitution,glass,gamma_n={gamma_n:e},v0={v0},clamp={clamp}");
    let r = 0.001;
    let v = drop_scene(GLASS, None, r, v0, json!({"gamma_n": gamma_n, "clamp": clamp}));
    match run_drop(&v, v0) {
        Ok((imp, m, r, e_star, _)) => {
            let k = 4.0 / 3.0 * e_star * r.sqrt();
            let e = imp.restitution();
            let e_ode = ode_restitution(gamma_n, m, k, v0, clamp);
            rows.push(Row::rel(&label, "e_vs_ode", e, e_ode, 2e-3));
            if clamp {
                let e_pade = pade_restitution(gamma_n, m, k, v0);
                rows.push(Row::rel(&label, "e_vs_pade", e, e_pade, 7e-3));
                // How far the approximant is from the exact e here (v* given).
                let v_star = beta(gamma_n, m, k).sqrt() * v0.powf(0.1);
                rows.push(Row::rel(
                    format!("{label},v*={v_star:.3}"),
                    "pade_vs_ode",
                    e_pade,
                    e_ode,
                    5e-3,
                ));
            }
        }
        Err(e) => rows.push(Row::error(label, &e)),
    }
}

/// Rows of the impact family.
pub fn rows(quick: bool) -> Vec<Row> {
    let mut rows = Vec::new();
    let speeds: &[f64] = if quick {
        &[0.01, 1.0, 10.0]
    } else {
        &[0.01, 0.1, 1.0, 10.0]
    };
    for &v0 in speeds {
        elastic(&mut rows, "glass-glass,R=1mm", GLASS, None, 0.001, v0);
    }
    let speeds: &[f64] = if quick { &[1.0] } else { &[0.01, 0.1, 1.0, 10.0] };
    for &v0 in speeds {
        elastic(&mut rows, "steel-aluminium,R=5mm", STEEL, Some(ALUMINIUM), 0.005, v0);
    }
    // γn giving v* ≈ 0.1 and 0.4 at 1 m/s for a 1 mm glass sphere on glass
    // (e ≈ 0.93 and 0.7).
    let gammas = [3e6, 4.7e7];
    let speeds: &[f64] = if quick { &[1.0] } else { &[0.1, 1.0, 10.0] };
    for &g in &gammas {
        for &v0 in speeds {
            restitution(&mut rows, g, v0, true);
            if !quick || g == gammas[1] {
                restitution(&mut rows, g, v0, false);
            }
        }
    }
    rows
}

//! §E3: the Chung & Ooi (Granular Matter 13, 2011) benchmarks 1–8 with
//! their materials and impact conditions (from the LIGGGHTS-PFM scripts,
//! `../shared/notes/dem-peer-codes.md` §3), wherever the paper's law can
//! express them.
//!
//! What eq. 1 and eqs. 3–7 cannot express:
//! - a restitution coefficient independent of the impact speed (eq. 1 gives
//!   e(v0)): test 3 is run at its single speed with γn chosen so that the
//!   exact (ODE) e at 3.9 m/s is e_in, which is exact for that speed only;
//!   tests 4–8 use the e the simulator measures in each impact;
//! - a tangential spring (Mindlin–Deresiewicz / Cundall–Strack): the stick
//!   and micro-slip phases of oblique impacts below the gross-sliding limit
//!   (tests 4–8 at small angles or spins). Those are `n/a` rows.
//!
//! Gross sliding (rigid-body impulses, solid spheres): the contact slip
//! v_t + Rω changes by Δ = −3.5 μ (1 + e) v_n, and the tangential velocity
//! of the sphere by −μ (1 + e) v_n m*/m. This holds for a pair with m* and
//! for a plane alike, and is what tests 4–8 check in their sliding range.
//!
//! Tolerances (docs/validation.md): elastic tests 1–2 as the impact family
//! (1e-3 on h_max and t_c, 1e-4 on the rebound); test 3's e against e_in:
//! 2e-3 (the simulator against the ODE, as in the impact family); Δv_t:
//! 1e-3 (a sliding contact's tangential impulse is μ times the normal one
//! at each kick, so only the time step enters); Δ(v_t + Rω): 1e-3 +
//! (5/7) h_max/R, because the torque's lever is R' = R − h (§M, model.md
//! item 1), not R, during the impact, lowering the spin change by up to
//! h_max/R; the rigid-body formula has R.

use serde_json::{json, Value};

use super::scenes::{self, Mat};
use super::Row;
use crate::closed_form::restitution::ode_restitution;
use crate::particles::Vec3;

const GLASS: Mat = Mat {
    e: 48e9,
    nu: 0.2,
    rho: 2800.0,
};
const LIMESTONE: Mat = Mat {
    e: 20e9,
    nu: 0.25,
    rho: 2500.0,
};
const AL_ALLOY: Mat = Mat {
    e: 70e9,
    nu: 0.3,
    rho: 2699.0,
};
const MG_ALLOY: Mat = Mat {
    e: 40e9,
    nu: 0.35,
    rho: 1800.0,
};
const AL_OXIDE: Mat = Mat {
    e: 380e9,
    nu: 0.23,
    rho: 4000.0,
};
const AL_ALLOY_4: Mat = Mat {
    e: 70e9,
    nu: 0.33,
    rho: 2700.0,
};
const STEEL: Mat = Mat {
    e: 208e9,
    nu: 0.3,
    rho: 7850.0,
};
const POLYETHYLENE: Mat = Mat {
    e: 1e9,
    nu: 0.4,
    rho: 1400.0,
};
const NYLON: Mat = Mat {
    e: 2.5e9,
    nu: 0.4,
    rho: 1000.0,
};
const COPPER: Mat = Mat {
    e: 120e9,
    nu: 0.35,
    rho: 8900.0,
};

/// A sphere of a two-body impact.
#[derive(Debug, Clone, Copy)]
struct Body {
    mat: Mat,
    r: f64,
    pos: [f64; 3],
    vel: [f64; 3],
    omega: [f64; 3],
}

/// What a two-body impact did.
struct Outcome {
    imp: scenes::Impact,
    /// Contact slip along its initial direction, before and after, m/s.
    slip: (f64, f64),
    /// Tangential velocity of body 0 along the slip direction, before and after.
    vt0: (f64, f64),
    /// m*/m0.
    mass_ratio: f64,
    /// Closed-form h_max / R0 (elastic, at the normal speed).
    h_over_r: f64,
}

/// Body 0 against body 1 (`Some`) or against the plane z = 0 of `wall`, at
/// the default time step.
fn two_body(a: Body, b: Option<Body>, wall: Mat, contact: Value) -> crate::Result<Outcome> {
    two_body_at(a, b, wall, contact, crate::timestep::DEFAULT_FRACTION)
}

/// [`two_body`] at dt = `dt_fraction` × min(T_R, t_c).
fn two_body_at(a: Body, b: Option<Body>, wall: Mat, contact: Value, dt_fraction: f64) -> crate::Result<Outcome> {
    let mut v = scenes::scene(
        a.mat,
        if b.is_none() { Some(Some(wall)) } else { None },
        vec![scenes::particle(a.pos, a.r, a.vel, a.omega)],
        contact,
        [0.0; 3],
    );
    v["time"]["dt_fraction"] = dt_fraction.into();
    if let Some(b) = b {
        v["materials"]["other"] = b.mat.json();
        v["particles"].as_array_mut().expect("groups").push(json!({"material": "other", "source": {"kind": "explicit", "particles": [scenes::particle(b.pos, b.r, b.vel, b.omega)]}}));
    }
    let (built, mut st) = scenes::start(&v)?;
    let mut world = built.world;
    let pair = b.is_some();
    let p = &world.particles;
    let n = if pair {
        (p.position[0] - p.position[1]).normalize()
    } else {
        Vec3::z()
    };
    let (m0, r0) = (p.mass[0], p.radius[0]);
    let (m_star, e_star, r_star) = if pair {
        let (m1, r1) = (p.mass[1], p.radius[1]);
        (
            m0 * m1 / (m0 + m1),
            world.e_star(p.material[0], p.material[1]),
            r0 * r1 / (r0 + r1),
        )
    } else {
        (m0, world.e_star(p.material[0], world.walls[0].material), r0)
    };
    let contact_velocity = |w: &crate::world::World| -> (Vec3, Vec3) {
        let p = &w.particles;
        let mut v = p.velocity[0] + p.angular_velocity[0].cross(&(-r0 * n));
        if pair {
            v -= p.velocity[1] + p.angular_velocity[1].cross(&(p.radius[1] * n));
        }
        (v - v.dot(&n) * n, p.velocity[0] - p.velocity[0].dot(&n) * n)
    };
    let (s0, vt0) = contact_velocity(&world);
    let t_hat = if s0.norm() > 0.0 { s0.normalize() } else { Vec3::x() };
    let vn = scenes::gap(&world, pair).1.abs();
    let (h_max, tc) = scenes::hertz_closed_form(m_star, r_star, e_star, vn);
    let flight = scenes::gap(&world, pair).0 / vn;
    let imp = scenes::impact(&mut world, &mut st, pair, flight + 20.0 * tc)?;
    let (s1, vt1) = contact_velocity(&world);
    Ok(Outcome {
        imp,
        slip: (s0.dot(&t_hat), s1.dot(&t_hat)),
        vt0: (vt0.dot(&t_hat), vt1.dot(&t_hat)),
        mass_ratio: m_star / m0,
        h_over_r: h_max / r0,
    })
}

/// The two sliding-limit rows of an oblique impact with friction μ.
fn sliding_rows(rows: &mut Vec<Row>, label: &str, o: &Outcome, mu: f64) {
    let e = o.imp.restitution();
    let vn = o.imp.vn_in;
    let d_slip = -3.5 * mu * (1.0 + e) * vn;
    rows.push(Row::rel(
        label,
        "delta(v_t+R*w)_m_per_s",
        o.slip.1 - o.slip.0,
        d_slip,
        1e-3 + 5.0 / 7.0 * o.h_over_r,
    ));
    let d_vt = -mu * (1.0 + e) * vn * o.mass_ratio;
    rows.push(Row::rel(label, "delta_v_t_m_per_s", o.vt0.1 - o.vt0.0, d_vt, 1e-3));
}

/// The time step of test 3 at restitution e_in, × min(T_R, t_c). Strong
/// damping has a first-order time-step error (damping at the stage velocity,
/// model.md item 7) whose size grows as e_in falls: measured at 0.05 / 0.025
/// / 0.0125 / 0.00625 (docs/validation.md, finding 3), e_in = 0.2 first meets
/// 2e-3 at 0.00625 and e_in = 0.4 at 0.0125; e_in ≥ 0.6 meets it at the
/// default. Each is the cheapest rung of that ladder meeting the tolerance,
/// so the row checks the model where the integration resolves it.
fn test3_dt_fraction(e_in: f64) -> f64 {
    let f = crate::timestep::DEFAULT_FRACTION;
    if e_in <= 0.2 {
        f / 8.0
    } else if e_in <= 0.4 {
        f / 4.0
    } else {
        f
    }
}

/// `,dt=…` for a row run away from the default time step, else empty.
fn dt_label(dt_fraction: f64) -> String {
    if dt_fraction == crate::timestep::DEFAULT_FRACTION {
        String::new()
    } else {
        format!(",dt={dt_fraction}min(T_R;t_c)")
    }
}

/// γn such that the exact (ODE, clamped) restitution at v0 is `e`.
fn gamma_for(e: f64, m_star: f64, k: f64, v0: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let f = |g: f64| ode_restitution(g, m_star, k, v0, true) - e;
    let mut hi = 1.0;
    while f(hi) > 0.0 {
        hi *= 4.0;
    }
    let mut lo = hi / 4.0;
    if f(lo) < 0.0 {
        lo = 0.0;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Test 7's two spheres of `mat` and radius `r` at ±0.2 m/s along x, both
/// spinning at ω0 = `w0` about y.
fn twin_spheres(mat: Mat, r: f64, w0: f64) -> (Body, Body) {
    let a = Body {
        mat,
        r,
        pos: [-r * 1.0005, 0.0, 0.0],
        vel: [0.2, 0.0, 0.0],
        omega: [0.0, w0, 0.0],
    };
    let b = Body {
        pos: [r * 1.0005, 0.0, 0.0],
        vel: [-0.2, 0.0, 0.0],
        ..a
    };
    (a, b)
}

fn on_plane(mat: Mat, r: f64, vt: f64, vn: f64, omega_y: f64) -> Body {
    Body {
        mat,
        r,
        pos: [0.0, 0.0, r * 1.0005],
        vel: [vt, 0.0, -vn],
        omega: [0.0, omega_y, 0.0],
    }
}

/// k = (4/3) E* √R* of a sphere on a rigid plane.
fn stiffness_on_rigid(mat: Mat, r: f64) -> f64 {
    4.0 / 3.0 * mat.plane_modulus() * r.sqrt()
}

fn elastic_rows(rows: &mut Vec<Row>, label: &str, o: &Outcome, m_star: f64, r_star: f64, e_star: f64) {
    let vn = o.imp.vn_in;
    let (h, tc) = scenes::hertz_closed_form(m_star, r_star, e_star, vn);
    rows.push(Row::rel(label, "h_max_m", o.imp.h_max, h, 1e-3));
    rows.push(Row::rel(label, "t_c_s", o.imp.t_c, tc, 1e-3));
    rows.push(Row::rel(label, "rebound_speed_m_per_s", o.imp.vn_out, vn, 1e-4));
}

/// Rows of the Chung & Ooi family.
pub fn rows(quick: bool) -> Vec<Row> {
    let mut rows = Vec::new();
    let push = |rows: &mut Vec<Row>, label: String, r: crate::Result<Vec<Row>>| match r {
        Ok(mut r) => rows.append(&mut r),
        Err(e) => rows.push(Row::error(label, &e)),
    };

    // Test 1: two identical spheres, R = 10 mm, each at 10 m/s towards the
    // other (relative speed 20 m/s), elastic.
    let t1: &[(&str, Mat)] = if quick {
        &[("glass", GLASS)]
    } else {
        &[("glass", GLASS), ("limestone", LIMESTONE)]
    };
    for &(name, mat) in t1 {
        let label = format!("chung_ooi/1,{name},R=10mm,v=+-10m/s");
        let r = 0.01;
        let res = (|| {
            let a = Body {
                mat,
                r,
                pos: [-r * 1.0005, 0.0, 0.0],
                vel: [10.0, 0.0, 0.0],
                omega: [0.0; 3],
            };
            let b = Body {
                pos: [r * 1.0005, 0.0, 0.0],
                vel: [-10.0, 0.0, 0.0],
                ..a
            };
            let o = two_body(a, Some(b), mat, json!({"gamma_n": 0.0, "mu_k": 0.35, "mu_s": 0.35}))?;
            let mut rs = Vec::new();
            elastic_rows(
                &mut rs,
                &label,
                &o,
                0.5 * mat.mass(r),
                0.5 * r,
                mat.plane_modulus() / 2.0,
            );
            Ok(rs)
        })();
        push(&mut rows, label, res);
    }

    // Test 2: sphere R = 0.1 m on a rigid plane at 0.2 m/s, elastic.
    let t2: &[(&str, Mat)] = if quick {
        &[("al_alloy", AL_ALLOY)]
    } else {
        &[("al_alloy", AL_ALLOY), ("mg_alloy", MG_ALLOY)]
    };
    for &(name, mat) in t2 {
        let label = format!("chung_ooi/2,{name},R=0.1m,v=0.2m/s,rigid_plane");
        let res = (|| {
            let r = 0.1;
            let o = two_body(
                on_plane(mat, r, 0.0, 0.2, 0.0),
                None,
                mat.rigid_partner(),
                json!({"gamma_n": 0.0}),
            )?;
            let mut rs = Vec::new();
            // E* of the rigid plane: V of the sphere (to 1e-9).
            elastic_rows(&mut rs, &label, &o, mat.mass(r), r, mat.plane_modulus());
            Ok(rs)
        })();
        push(&mut rows, label, res);
    }

    // Test 3: e_out against e_in at v = 3.9 m/s, R = 2.5 mm, rigid plane.
    rows.push(Row::not_expressible(
        "chung_ooi/3,e_in_over_speeds",
        "a restitution coefficient independent of the impact speed; eq. 1 gives e(v0). Run below at its one speed",
    ));
    let t3: &[(&str, Mat)] = &[
        ("al_oxide", AL_OXIDE),
        (
            "cast_iron",
            Mat {
                e: 100e9,
                nu: 0.25,
                rho: 7000.0,
            },
        ),
    ];
    let e_ins: &[f64] = if quick { &[0.6] } else { &[0.2, 0.4, 0.6, 0.8, 1.0] };
    for &(name, mat) in if quick { &t3[..1] } else { t3 } {
        for &e_in in e_ins {
            let dt_fraction = test3_dt_fraction(e_in);
            let label = format!("chung_ooi/3,{name},e_in={e_in},v=3.9m/s{}", dt_label(dt_fraction));
            let res = (|| {
                let r = 0.0025;
                let gamma = gamma_for(e_in, mat.mass(r), stiffness_on_rigid(mat, r), 3.9);
                let o = two_body_at(
                    on_plane(mat, r, 0.0, 3.9, 0.0),
                    None,
                    mat.rigid_partner(),
                    json!({"gamma_n": gamma}),
                    dt_fraction,
                )?;
                Ok(vec![Row::rel(&label, "e_out", o.imp.restitution(), e_in, 2e-3)])
            })();
            push(&mut rows, label, res);
        }
    }

    // Test 4: Al oxide sphere on an Al alloy plane, |v| = 3.9 m/s at angle θ
    // from the normal, μ = 0.092, e ≈ 0.98 (γn fitted at the normal speed of
    // θ = 45°); gross sliding for tanθ ≥ 3.5 μ (1 + e), θ ≳ 32.5°.
    rows.push(Row::not_expressible(
        "chung_ooi/4,theta<32.5deg",
        "a tangential spring for the stick phase",
    ));
    let r4 = 0.0025;
    let gamma4 = gamma_for(
        0.98,
        AL_OXIDE.mass(r4),
        4.0 / 3.0
            * (AL_OXIDE.plane_modulus() * AL_ALLOY_4.plane_modulus()
                / (AL_OXIDE.plane_modulus() + AL_ALLOY_4.plane_modulus()))
            * r4.sqrt(),
        3.9 * 0.5f64.sqrt(),
    );
    let thetas: &[f64] = if quick {
        &[60.0]
    } else {
        &[40.0, 50.0, 60.0, 70.0, 80.0]
    };
    for &theta in thetas {
        let label = format!("chung_ooi/4,theta={theta}deg");
        let res = (|| {
            let t = f64::to_radians(theta);
            let o = two_body(
                on_plane(AL_OXIDE, r4, 3.9 * t.sin(), 3.9 * t.cos(), 0.0),
                None,
                AL_ALLOY_4,
                json!({"gamma_n": gamma4, "mu_k": 0.092, "mu_s": 0.092}),
            )?;
            let mut rs = Vec::new();
            sliding_rows(&mut rs, &label, &o, 0.092);
            Ok(rs)
        })();
        push(&mut rows, label, res);
    }

    // Test 5: v_n = 5 m/s, v_t up to 21 m/s, e = 1, μ = 0.3, R = 0.01 mm,
    // rigid plane; gross sliding for v_t/v_n ≥ 3.5 μ (1 + e) = 2.1.
    rows.push(Row::not_expressible(
        "chung_ooi/5,v_t<10.5m/s",
        "a tangential spring for the stick phase",
    ));
    let t5: &[(&str, Mat)] = if quick {
        &[("steel", STEEL)]
    } else {
        &[("steel", STEEL), ("polyethylene", POLYETHYLENE)]
    };
    let vts: &[f64] = if quick { &[21.0] } else { &[12.0, 21.0] };
    for &(name, mat) in t5 {
        for &vt in vts {
            let label = format!("chung_ooi/5,{name},v_t={vt}m/s");
            let res = (|| {
                let o = two_body(
                    on_plane(mat, 1e-5, vt, 5.0, 0.0),
                    None,
                    mat.rigid_partner(),
                    json!({"gamma_n": 0.0, "mu_k": 0.3, "mu_s": 0.3}),
                )?;
                let mut rs = Vec::new();
                sliding_rows(&mut rs, &label, &o, 0.3);
                Ok(rs)
            })();
            push(&mut rows, label, res);
        }
    }

    // Test 6: normal impact at 0.2 m/s with spin ω0, R = 0.1 m, e = 0.5
    // (γn fitted at 0.2 m/s: exact, one speed), μ = 0.4, rigid plane;
    // gross sliding for R ω0 ≥ 3.5 μ (1 + e) v_n, ω0 ≥ 4.2 rad/s.
    rows.push(Row::not_expressible(
        "chung_ooi/6,w0<4.2rad/s",
        "a tangential spring for the stick phase",
    ));
    let t6: &[(&str, Mat)] = if quick {
        &[("al_alloy", AL_ALLOY)]
    } else {
        &[("al_alloy", AL_ALLOY), ("nylon", NYLON)]
    };
    let w0s: &[f64] = if quick { &[21.0] } else { &[10.0, 21.0] };
    for &(name, mat) in t6 {
        for &w0 in w0s {
            let label = format!("chung_ooi/6,{name},w0={w0}rad/s");
            let res = (|| {
                let r = 0.1;
                let gamma = gamma_for(0.5, mat.mass(r), stiffness_on_rigid(mat, r), 0.2);
                let o = two_body(
                    on_plane(mat, r, 0.0, 0.2, w0),
                    None,
                    mat.rigid_partner(),
                    json!({"gamma_n": gamma, "mu_k": 0.4, "mu_s": 0.4}),
                )?;
                let mut rs = Vec::new();
                rs.push(Row::rel(&label, "e", o.imp.restitution(), 0.5, 2e-3));
                sliding_rows(&mut rs, &label, &o, 0.4);
                Ok(rs)
            })();
            push(&mut rows, label, res);
        }
    }

    // Test 7: two identical spheres, R = 0.1 m, ±0.2 m/s, spins such that
    // the surfaces slip at 2 R ω0 at the contact; e = 0.5 (γn fitted), μ = 0.4;
    // gross sliding for 2 R ω0 ≥ 3.5 μ (1 + e) 0.4 m/s, ω0 ≥ 4.2 rad/s.
    rows.push(Row::not_expressible(
        "chung_ooi/7,w0<4.2rad/s",
        "a tangential spring for the stick phase",
    ));
    if !quick {
        for &(name, mat) in &[("al_alloy", AL_ALLOY), ("copper", COPPER)] {
            let label = format!("chung_ooi/7,{name},w0=10rad/s");
            let res = (|| {
                let r: f64 = 0.1;
                let k = 4.0 / 3.0 * (mat.plane_modulus() / 2.0) * (0.5 * r).sqrt();
                let gamma = gamma_for(0.5, 0.5 * mat.mass(r), k, 0.4);
                let (a, b) = twin_spheres(mat, r, 10.0);
                let o = two_body(a, Some(b), mat, json!({"gamma_n": gamma, "mu_k": 0.4, "mu_s": 0.4}))?;
                let mut rs = Vec::new();
                rs.push(Row::rel(&label, "e", o.imp.restitution(), 0.5, 2e-3));
                sliding_rows(&mut rs, &label, &o, 0.4);
                Ok(rs)
            })();
            push(&mut rows, label, res);
        }
    }

    // Test 8: as test 6 against a sphere of 5 R and 1000 ρ (a quasi-wall),
    // same material otherwise (equal shear modulus, case B).
    rows.push(Row::not_expressible(
        "chung_ooi/8,w0<4.2rad/s",
        "a tangential spring for the stick phase",
    ));
    if !quick {
        for &(name, mat) in &[("al_alloy", AL_ALLOY), ("nylon", NYLON)] {
            let label = format!("chung_ooi/8,{name},R2=5R,rho2=1000rho,w0=21rad/s");
            let res = (|| {
                let r: f64 = 0.1;
                let big = Mat {
                    rho: 1000.0 * mat.rho,
                    ..mat
                };
                let (m1, m2) = (mat.mass(r), big.mass(5.0 * r));
                let m_star = m1 * m2 / (m1 + m2);
                let k = 4.0 / 3.0 * (mat.plane_modulus() / 2.0) * (r * 5.0 * r / (6.0 * r)).sqrt();
                let gamma = gamma_for(0.5, m_star, k, 0.2);
                let a = Body {
                    mat,
                    r,
                    pos: [0.0, 0.0, 6.0 * r * 1.0001],
                    vel: [0.0, 0.0, -0.2],
                    omega: [0.0, 21.0, 0.0],
                };
                let b = Body {
                    mat: big,
                    r: 5.0 * r,
                    pos: [0.0; 3],
                    vel: [0.0; 3],
                    omega: [0.0; 3],
                };
                let o = two_body(a, Some(b), mat, json!({"gamma_n": gamma, "mu_k": 0.4, "mu_s": 0.4}))?;
                let mut rs = Vec::new();
                rs.push(Row::rel(&label, "e", o.imp.restitution(), 0.5, 2e-3));
                sliding_rows(&mut rs, &label, &o, 0.4);
                Ok(rs)
            })();
            push(&mut rows, label, res);
        }
    }
    history_rows(&mut rows, quick);
    terms_rows(&mut rows, quick);
    rows
}

/// A two-body impact of a law with a Cundall–Strack spring integrated
/// directly: the normal force ([`SpringNormal`]), the spring k_t = 8 G*
/// √(R* h) with its Coulomb cap μ|F^n|, contact-point levers R_b − s_b h
/// (as the law), no tangential damping, in the plane of the impact (normal
/// overlap h, slip u along its initial direction). Symplectic Euler at
/// t_c/200000 per step: the error of this reference is O(1e-5), far below
/// the tolerances, so a row compares the simulator's own time-step error
/// (as `e_vs_ode` does for the normal).
#[derive(Debug, Clone, Copy)]
struct HistoryImpact {
    m_star: f64,
    e_star: f64,
    r_star: f64,
    g_star: f64,
    normal: SpringNormal,
    mu: f64,
    /// 1/m, 1/I and R of body 0, and of body 1 (zeros for a wall but R).
    bodies: [(f64, f64, f64); 2],
    /// The share s_b of the overlap by which each body's lever shortens.
    share: [f64; 2],
}

/// The normal force beside the spring: LIGGGHTS' Hertz force with damping
/// β (`hertz_history`: levers R − h/2) or the paper's eq. 1 with γn,
/// clamped (the composed law of eq. 1 and the spring: levers R − s h, the
/// whole overlap on the sphere against a wall).
#[derive(Debug, Clone, Copy)]
enum SpringNormal {
    Liggghts { beta: f64 },
    Paper { gamma_n: f64 },
}

impl HistoryImpact {
    /// F^n at overlap h > 0 and approach speed w = dh/dt.
    fn normal_force(&self, h: f64, w: f64) -> f64 {
        use crate::contact::hertz_mindlin_liggghts::liggghts_hertz_normal;
        use crate::contact::normal_force::{hertz_stiffness, oquendo_munoz_normal};
        let f = match self.normal {
            SpringNormal::Liggghts { beta } => {
                liggghts_hertz_normal(self.e_star, self.r_star, self.m_star, beta, h, -w, false)
            }
            SpringNormal::Paper { gamma_n } => oquendo_munoz_normal(
                hertz_stiffness(self.e_star, self.r_star),
                h,
                self.m_star,
                gamma_n,
                -w,
                true,
            ),
        };
        f.total()
    }
}

/// What the reference impact gives: (e, Δslip, Δv_t of body 0), from the
/// normal speed, the relative tangential velocity `v_rel` = (v_0 − v_1)·t̂
/// and `spin` Ω_b = (ω_b × n̂)·t̂ of each body (slip u = v_rel − Σ R'_b Ω_b,
/// so that the lever R' = R − h/2 changing with h is followed exactly).
fn history_reference(c: &HistoryImpact, vn: f64, v_rel: f64, spin: [f64; 2]) -> (f64, f64, f64) {
    let (_, tc) = scenes::hertz_closed_form(c.m_star, c.r_star, c.e_star, vn);
    let dt = tc / 200_000.0;
    let slip = |v_rel: f64, spin: &[f64; 2], h: f64| -> f64 {
        v_rel - (0..2).map(|b| (c.bodies[b].2 - c.share[b] * h) * spin[b]).sum::<f64>()
    };
    let u0 = slip(v_rel, &spin, 0.0);
    // h overlap, w = dh/dt, xi spring; v_rel, v0 (body 0) and spins evolve.
    let (mut h, mut w, mut xi, mut vr, mut v0) = (0.0f64, vn, 0.0f64, v_rel, 0.0f64);
    let mut om = spin;
    let mut touched = false;
    for _ in 0..10_000_000u64 {
        if h > 0.0 {
            touched = true;
        } else if touched {
            break;
        }
        let hp = h.max(0.0);
        let fn_total = if hp > 0.0 { c.normal_force(hp, w) } else { 0.0 };
        let kt = 8.0 * c.g_star * (c.r_star * hp).sqrt();
        let ft = if hp > 0.0 {
            let trial = -kt * xi;
            let cap = c.mu * fn_total.abs();
            if trial.abs() > cap {
                xi = -cap * trial.signum() / kt;
                cap * trial.signum()
            } else {
                trial
            }
        } else {
            0.0
        };
        w -= fn_total / c.m_star * dt;
        vr += ft * (c.bodies[0].0 + c.bodies[1].0) * dt;
        v0 += ft * c.bodies[0].0 * dt;
        for b in 0..2 {
            om[b] -= (c.bodies[b].2 - c.share[b] * hp) * ft * c.bodies[b].1 * dt;
        }
        h += w * dt;
        if h > 0.0 {
            xi += slip(vr, &om, h) * dt;
        }
    }
    (-w / vn, slip(vr, &om, 0.0) - u0, v0)
}

/// Rows of one impact with `hertz_history` against [`history_reference`].
fn history_case_rows(
    label: &str,
    a: Body,
    b: Option<Body>,
    wall: Mat,
    restitution: f64,
    mu: f64,
    dt_fraction: f64,
) -> crate::Result<Vec<Row>> {
    use crate::contact::hertz_mindlin_liggghts::beta_from_restitution;
    let contact = json!({"law": "hertz_history", "restitution": restitution, "mu": mu, "tangential_damping": false});
    let normal = SpringNormal::Liggghts {
        beta: beta_from_restitution(restitution),
    };
    let case = SpringCase {
        a,
        b,
        wall,
        contact,
        normal,
        mu,
        dt_fraction,
    };
    spring_case_rows(label, &case)
}

/// One impact of body `a` against `b` or a plane of `wall`, with a law of
/// a normal force and a Cundall–Strack spring (`contact`; its normal force
/// `normal`, friction `mu`), at dt = `dt_fraction` × min(T_R, t_c).
struct SpringCase {
    a: Body,
    b: Option<Body>,
    wall: Mat,
    contact: Value,
    normal: SpringNormal,
    mu: f64,
    dt_fraction: f64,
}

/// Rows of one [`SpringCase`] against [`history_reference`].
fn spring_case_rows(label: &str, case: &SpringCase) -> crate::Result<Vec<Row>> {
    use crate::contact::hertz_mindlin_liggghts::liggghts_shear_modulus;
    let SpringCase {
        a,
        b,
        wall,
        normal,
        mu,
        dt_fraction,
        ..
    } = *case;
    let o = two_body_at(a, b, wall, case.contact.clone(), dt_fraction)?;
    let other = b.map(|b| b.mat).unwrap_or(wall);
    let (va, vb) = (a.mat.plane_modulus(), other.plane_modulus());
    let m0 = a.mat.mass(a.r);
    let body = |m: Mat, r: f64| (1.0 / m.mass(r), 1.0 / (0.4 * m.mass(r) * r * r), r);
    let (m_star, r_star, b1) = match b {
        Some(b) => {
            let m1 = b.mat.mass(b.r);
            (m0 * m1 / (m0 + m1), a.r * b.r / (a.r + b.r), body(b.mat, b.r))
        }
        None => (m0, a.r, (0.0, 0.0, 0.0)),
    };
    let c = HistoryImpact {
        m_star,
        e_star: va * vb / (va + vb),
        r_star,
        g_star: liggghts_shear_modulus(a.mat.e, a.mat.nu, other.e, other.nu),
        normal,
        mu,
        bodies: [body(a.mat, a.r), b1],
        share: match (normal, b) {
            (SpringNormal::Liggghts { .. }, _) => [0.5, 0.5],
            (SpringNormal::Paper { .. }, None) => [1.0, 0.0],
            (SpringNormal::Paper { .. }, Some(b)) => {
                let (v0, v1) = (a.mat.plane_modulus(), b.mat.plane_modulus());
                [v1 / (v0 + v1), v0 / (v0 + v1)]
            }
        },
    };
    let vn = o.imp.vn_in;
    // Tangent t̂ of the initial slip and each body's Ω = (ω × n̂)·t̂.
    let v3 = |x: [f64; 3]| Vec3::new(x[0], x[1], x[2]);
    let n = match b {
        Some(b) => (v3(a.pos) - v3(b.pos)).normalize(),
        None => Vec3::z(),
    };
    let (v1, w1, r1) = b
        .map(|b| (v3(b.vel), v3(b.omega), b.r))
        .unwrap_or((Vec3::zeros(), Vec3::zeros(), 0.0));
    let dv = v3(a.vel) - v1;
    let s0 = dv - (a.r * v3(a.omega) + r1 * w1).cross(&n);
    let s0 = s0 - s0.dot(&n) * n;
    let t_hat = if s0.norm() > 0.0 { s0.normalize() } else { Vec3::x() };
    let spin = [v3(a.omega).cross(&n).dot(&t_hat), w1.cross(&n).dot(&t_hat)];
    let (e, d_slip, d_vt) = history_reference(&c, vn, dv.dot(&t_hat), spin);
    // Scales: the gross-sliding changes 3.5 μ(1+e) v_n and μ(1+e) v_n m*/m0,
    // so that a row in the stick range (small changes) is not divided by ~0.
    let slip_scale = (3.5 * mu * (1.0 + e) * vn).max(d_slip.abs());
    let vt_scale = (mu * (1.0 + e) * vn * o.mass_ratio).max(d_vt.abs());
    let measured_slip = o.slip.1 - o.slip.0;
    let measured_vt = o.vt0.1 - o.vt0.0;
    Ok(vec![
        Row::rel(label, "e_vs_history_ode", o.imp.restitution(), e, 2e-3),
        Row::new(
            label,
            "delta(v_t+R*w)_vs_history_ode/(3.5mu(1+e)v_n)",
            measured_slip,
            d_slip,
            (measured_slip - d_slip).abs() / slip_scale,
            2e-3,
        ),
        Row::new(
            label,
            "delta_v_t_vs_history_ode/(mu(1+e)v_n m*/m)",
            measured_vt,
            d_vt,
            (measured_vt - d_vt).abs() / vt_scale,
            2e-3,
        ),
    ])
}

/// The `hertz_history` cases run at half the default time step, 0.025 ×
/// min(T_R, t_c), and why (docs/validation.md, finding 7, with the errors at
/// both steps): at the default their time-step error is 2.3e-3–2.9e-3
/// against the 2e-3 tolerance. The Al alloy impacts at e = 0.5 on the rigid
/// plane and on its twin (tests 6, 7, every spin: e is set by the normal
/// damping alone, evaluated at the lagged velocity as in test 3), the
/// polyethylene stick case at v_t = 1 m/s (test 5) and nylon at ω0 = 4
/// rad/s against the quasi-wall (test 8, just below the 4.2 rad/s limit):
/// micro-slip that starts and stops within a step.
const HISTORY_FINER: [&str; 4] = [
    "chung_ooi/5,hertz_history,polyethylene,v_t=1m/s",
    "chung_ooi/6,hertz_history,al_alloy,",
    "chung_ooi/7,hertz_history,al_alloy,",
    "chung_ooi/8,hertz_history,nylon,R2=5R,rho2=1000rho,w0=4rad/s",
];

/// The time step of a `hertz_history` case (× min(T_R, t_c)) and its label
/// with the time step added when it is not the default.
fn history_case(label: String) -> (String, f64) {
    let f = crate::timestep::DEFAULT_FRACTION;
    let f = if HISTORY_FINER.iter().any(|p| label.starts_with(p)) {
        f / 2.0
    } else {
        f
    };
    (format!("{label}{}", dt_label(f)), f)
}

/// Tests 4–8 over their whole range, stick phase included, with the
/// peer-compatible law `hertz_history` (a tangential spring, SPEC §M9),
/// against the same law's impact integrated directly. The paper's law's
/// `n/a` rows above stay: its law has no spring.
fn history_rows(rows: &mut Vec<Row>, quick: bool) {
    let push = |rows: &mut Vec<Row>, label: String, r: crate::Result<Vec<Row>>| match r {
        Ok(mut r) => rows.append(&mut r),
        Err(e) => rows.push(Row::error(label, &e)),
    };
    // Test 4: |v| = 3.9 m/s at θ, Al oxide on Al alloy, e = 0.98, μ = 0.092.
    let thetas: &[f64] = if quick {
        &[20.0]
    } else {
        &[5.0, 15.0, 25.0, 35.0, 45.0, 60.0, 80.0]
    };
    for &theta in thetas {
        let (label, dt_fraction) = history_case(format!("chung_ooi/4,hertz_history,theta={theta}deg"));
        let t = f64::to_radians(theta);
        let a = on_plane(AL_OXIDE, 0.0025, 3.9 * t.sin(), 3.9 * t.cos(), 0.0);
        let res = history_case_rows(&label, a, None, AL_ALLOY_4, 0.98, 0.092, dt_fraction);
        push(rows, label, res);
    }
    if quick {
        return;
    }
    // Test 5: v_n = 5 m/s, v_t from stick to sliding, R = 0.01 mm, e = 1, μ = 0.3.
    for &(name, mat) in &[("steel", STEEL), ("polyethylene", POLYETHYLENE)] {
        for &vt in &[1.0, 4.0, 8.0, 12.0, 21.0] {
            let (label, dt_fraction) = history_case(format!("chung_ooi/5,hertz_history,{name},v_t={vt}m/s"));
            let a = on_plane(mat, 1e-5, vt, 5.0, 0.0);
            let res = history_case_rows(&label, a, None, mat.rigid_partner(), 1.0, 0.3, dt_fraction);
            push(rows, label, res);
        }
    }
    // Test 6: v_n = 0.2 m/s with spin ω0, R = 0.1 m, e = 0.5, μ = 0.4.
    for &(name, mat) in &[("al_alloy", AL_ALLOY), ("nylon", NYLON)] {
        for &w0 in &[0.175, 1.0, 2.0, 4.0, 10.0, 21.0] {
            let (label, dt_fraction) = history_case(format!("chung_ooi/6,hertz_history,{name},w0={w0}rad/s"));
            let a = on_plane(mat, 0.1, 0.0, 0.2, w0);
            let res = history_case_rows(&label, a, None, mat.rigid_partner(), 0.5, 0.4, dt_fraction);
            push(rows, label, res);
        }
    }
    // Test 7: two identical spheres, ±0.2 m/s, equal spins ω0, e = 0.5, μ = 0.4.
    for &(name, mat) in &[("al_alloy", AL_ALLOY), ("copper", COPPER)] {
        for &w0 in &[1.0, 4.0, 10.0] {
            let (label, dt_fraction) = history_case(format!("chung_ooi/7,hertz_history,{name},w0={w0}rad/s"));
            let (a, b) = twin_spheres(mat, 0.1, w0);
            let res = history_case_rows(&label, a, Some(b), mat, 0.5, 0.4, dt_fraction);
            push(rows, label, res);
        }
    }
    // Test 8: against a sphere of 5 R and 1000 ρ, e = 0.5, μ = 0.4.
    for &(name, mat) in &[("al_alloy", AL_ALLOY), ("nylon", NYLON)] {
        for &w0 in &[1.0, 4.0, 21.0] {
            let (label, dt_fraction) = history_case(format!(
                "chung_ooi/8,hertz_history,{name},R2=5R,rho2=1000rho,w0={w0}rad/s"
            ));
            let r: f64 = 0.1;
            let big = Mat {
                rho: 1000.0 * mat.rho,
                ..mat
            };
            let a = Body {
                mat,
                r,
                pos: [0.0, 0.0, 6.0 * r * 1.0001],
                vel: [0.0, 0.0, -0.2],
                omega: [0.0, w0, 0.0],
            };
            let b = Body {
                mat: big,
                r: 5.0 * r,
                pos: [0.0; 3],
                vel: [0.0; 3],
                omega: [0.0; 3],
            };
            let res = history_case_rows(&label, a, Some(b), mat, 0.5, 0.4, dt_fraction);
            push(rows, label, res);
        }
    }
}

/// The contact of a law composed of the paper's eq. 1 (γn) and a
/// Cundall–Strack spring (μ, no tangential damping): a combination of
/// terms (`contact::terms`) that neither the paper nor `hertz_history` is.
fn eq1_spring(gamma_n: f64, mu: f64) -> (Value, SpringNormal) {
    let contact = json!({
        "law": "terms",
        "normal": {"term": "oquendo_munoz_2008", "gamma_n": gamma_n},
        "tangential": {"term": "cundall_strack_1979", "mu": mu},
    });
    (contact, SpringNormal::Paper { gamma_n })
}

/// Tests 4, 6 and 7 over their whole range, stick phase included, with the
/// composed law of the paper's eq. 1 and a Cundall–Strack spring
/// ([`eq1_spring`]), against the same law's impact integrated directly: the
/// stick range that the paper's law cannot express (its `n/a` rows above),
/// with the paper's normal force and γn fitted as in its rows.
fn terms_rows(rows: &mut Vec<Row>, quick: bool) {
    let case = |rows: &mut Vec<Row>, label: String, a: Body, b: Option<Body>, wall: Mat, gamma_n: f64, mu: f64| {
        let (contact, normal) = eq1_spring(gamma_n, mu);
        let c = SpringCase {
            a,
            b,
            wall,
            contact,
            normal,
            mu,
            dt_fraction: crate::timestep::DEFAULT_FRACTION,
        };
        match spring_case_rows(&label, &c) {
            Ok(mut r) => rows.append(&mut r),
            Err(e) => rows.push(Row::error(label, &e)),
        }
    };
    // Test 4: γn for e = 0.98 at the normal speed of θ = 45°, as above.
    let r4: f64 = 0.0025;
    let v_ox = AL_OXIDE.plane_modulus();
    let v_al = AL_ALLOY_4.plane_modulus();
    let k4 = 4.0 / 3.0 * (v_ox * v_al / (v_ox + v_al)) * r4.sqrt();
    let gamma4 = gamma_for(0.98, AL_OXIDE.mass(r4), k4, 3.9 * 0.5f64.sqrt());
    let thetas: &[f64] = if quick {
        &[20.0]
    } else {
        &[5.0, 15.0, 25.0, 35.0, 45.0, 60.0, 80.0]
    };
    for &theta in thetas {
        let t = f64::to_radians(theta);
        let a = on_plane(AL_OXIDE, r4, 3.9 * t.sin(), 3.9 * t.cos(), 0.0);
        let label = format!("chung_ooi/4,eq1+cundall_strack,theta={theta}deg");
        case(rows, label, a, None, AL_ALLOY_4, gamma4, 0.092);
    }
    if quick {
        return;
    }
    // Test 6: γn for e = 0.5 at 0.2 m/s, μ = 0.4, spins from stick to sliding.
    let r: f64 = 0.1;
    let gamma6 = gamma_for(0.5, AL_ALLOY.mass(r), stiffness_on_rigid(AL_ALLOY, r), 0.2);
    for &w0 in &[0.175, 1.0, 2.0, 4.0, 10.0, 21.0] {
        let label = format!("chung_ooi/6,eq1+cundall_strack,al_alloy,w0={w0}rad/s");
        let a = on_plane(AL_ALLOY, r, 0.0, 0.2, w0);
        case(rows, label, a, None, AL_ALLOY.rigid_partner(), gamma6, 0.4);
    }
    // Test 7: two Al alloy spheres at ±0.2 m/s, equal spins.
    let k7 = 4.0 / 3.0 * (AL_ALLOY.plane_modulus() / 2.0) * (0.5 * r).sqrt();
    let gamma7 = gamma_for(0.5, 0.5 * AL_ALLOY.mass(r), k7, 0.4);
    for &w0 in &[1.0, 4.0, 10.0] {
        let label = format!("chung_ooi/7,eq1+cundall_strack,al_alloy,w0={w0}rad/s");
        let (a, b) = twin_spheres(AL_ALLOY, r, w0);
        case(rows, label, a, Some(b), AL_ALLOY, gamma7, 0.4);
    }
}

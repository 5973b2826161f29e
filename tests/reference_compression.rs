//! reference/compression (see its README, "granudem comparison"): the LIGGGHTS servo-piston compression e(p) of 555 grains (hertz/tangential history,
//! μ = 0.5 between grains, μ = 0 on the walls, e = 0.5, E = 1e8 Pa, real gravity, dt = 1e-6 s).
//!
//! - `pour_scene_is_the_peers_packing`: `scene.json` builds the peer's initial packing exactly.
//! - `reference_compression_table` (fast, CI): compares granudem's 8 stored runs
//!   (`reference/compression/granudem_e_p_r{0..7}.csv`, `granudem_pour_r{0..7}.csv`: r0 `scene.json`, r1..r7 one
//!   grain moved by 1e-9 m — other trajectories of the same preparation) with the peer's `e_p.csv`, prints and
//!   snapshots the rounded table.
//! - `stored_run_r0_is_reproduced` (CI, ≈ 45 s): reruns r0 into the target's tmp dir and checks it is the stored
//!   `granudem_*_r0.csv` to the written digits, so the table is of the current code.
//! - `reference_compression_run` (`#[ignore]`, minutes): reruns granudem — the pour of `scene.json` (0.2 s), then
//!   `calibrate::oedometer::compress` at stress scale 1 (gravity not ramped) with a schedule equal to the peer's
//!   measured p = (σ_v,piston + 2σ_h)/3 converted to granudem's p (whose σ_v is the mean of piston and floor: + W/(6A))
//!   — and rewrites those CSVs:
//!   `cargo test --release --test reference_compression -- --ignored --nocapture`
//!   (`GRANUDEM_COMPRESSION_DRAG=none` disables the oedometer's background drag, as for the stored runs; `GRANUDEM_COMPRESSION_OUT=DIR`
//!   writes elsewhere than `reference/compression/`).
//!
//! Conventions (reference/compression/README.md, "granudem comparison"): the side wall is frictionless, so at rest
//! floor − piston = W exactly and granudem's σ_v,piston = σ_v,mean − W/(2A); e uses V = π R_c² z_piston on both sides.

mod common;

use granudem::reference::ComparisonRow;
use std::path::{Path, PathBuf};

const SCENE: &str = "compression";

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/compression")
}

#[test]
fn pour_scene_is_the_peers_packing() {
    let built = granudem::scene::Scene::load(&dir().join("scene.json"))
        .unwrap()
        .build()
        .unwrap();
    let p = &built.world.particles;
    assert_eq!(p.len(), 555);
    // V_solid of reference/compression/README.md.
    let v = p.solid_volume();
    assert!(
        (v / 2.465228138e-6 - 1.0).abs() < 1e-9,
        "solid volume {v:.9e} m^3 vs the peer's 2.465228138e-6 m^3"
    );
    let granudem::contact::ContactLaw::HertzHistory(law) = built.world.law else {
        panic!("the compression scene uses hertz_history")
    };
    assert_eq!(
        (law.mu, law.mu_wall),
        (0.5, 0.0),
        "mu = 0.5 between grains, 0 on the walls"
    );
}

/// A small CSV as (header, rows of numbers).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header = lines.next().unwrap().split(',').map(|s| s.trim().to_string()).collect();
    let rows = lines
        .map(|l| l.split(',').map(|s| s.trim().parse().unwrap_or(f64::NAN)).collect())
        .collect();
    (header, rows)
}

fn col(h: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let k = h
        .iter()
        .position(|x| x == name)
        .unwrap_or_else(|| panic!("no column {name} in {h:?}"));
    rows.iter().map(|r| r[k]).collect()
}

/// y at x by linear interpolation in ln x over the (increasing) points; outside, the nearest segment is extended
/// (used within 2% of an end only: the schedule targets the peer's pressures).
fn interp_log(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    let k = (1..n - 1).find(|&k| x < xs[k]).unwrap_or(n - 1);
    let (x0, x1) = (xs[k - 1].ln(), xs[k].ln());
    ys[k - 1] + (ys[k] - ys[k - 1]) * (x.ln() - x0) / (x1 - x0)
}

fn row(quantity: String, granudem: f64, peer_value: f64, tolerance: f64) -> ComparisonRow {
    let difference = granudem - peer_value;
    ComparisonRow {
        scene: SCENE.into(),
        quantity,
        peer: "liggghts 3.8 seed 1".into(),
        metric: "abs".into(),
        granudem,
        peer_value,
        difference,
        tolerance,
        pass: difference.abs() <= tolerance,
    }
}

/// Packing weight per piston area, Pa (README: 192.4 Pa, measured by the peer as floor − piston).
fn weight_per_area() -> f64 {
    2500.0 * 2.465228138e-6 * 9.81 / (std::f64::consts::PI * 0.01 * 0.01)
}

/// Realisations stored under reference/compression: r0 is `scene.json` as given, r1..r5 the same with grain
/// 100·k moved by 1e-9 m (GRANUDEM_COMPRESSION_PERTURB), r6 and r7 with grain 50 and 150 moved, all without the
/// background drag.
const REALISATIONS: usize = 8;

/// Our quantities of one stored run, in the peer's definitions, at the peer's converged levels.
fn our_quantities(ours: &Path, pour: &Path) -> Vec<(String, f64, f64)> {
    let (ph, pr) = read_csv(&dir().join("e_p.csv"));
    let (gh, gr) = read_csv(ours);
    let (puh, pur) = read_csv(pour);
    let mut q = Vec::new();
    let top = col(&puh, &pur, "top_m")[0];
    q.push(("pour: highest top z_max [mm]".to_string(), top * 1e3, 15.7616));
    let peer_conv = col(&ph, &pr, "converged");
    let peer_sv = col(&ph, &pr, "sigma_v_piston_Pa");
    let peer_p = col(&ph, &pr, "p_Pa");
    let peer_e = col(&ph, &pr, "e");
    let peer_k0 = col(&ph, &pr, "K0_sigma_h_over_sigma_v");
    // Ours in the peer's definitions (σ_v from the piston).
    let wa = weight_per_area();
    let sh = col(&gh, &gr, "sigma_h_pa");
    let e = col(&gh, &gr, "e");
    let sv: Vec<f64> = col(&gh, &gr, "sigma_v_pa").iter().map(|s| s - 0.5 * wa).collect();
    let p: Vec<f64> = sv.iter().zip(&sh).map(|(v, h)| (v + 2.0 * h) / 3.0).collect();
    let k0: Vec<f64> = sv.iter().zip(&sh).map(|(v, h)| h / v).collect();
    for k in 0..peer_p.len() {
        if peer_conv[k] != 1.0 {
            continue; // 1 kPa: the peer's piston had not converged (σ_v 752 Pa ± 21 %).
        }
        let tag = format!("{:.0}", peer_sv[k]);
        q.push((
            format!("e at peer p = {:.0} Pa (sigma_v {tag})", peer_p[k]),
            interp_log(&p, &e, peer_p[k]),
            peer_e[k],
        ));
        q.push((
            format!("e at peer sigma_v,piston = {tag} Pa"),
            interp_log(&sv, &e, peer_sv[k]),
            peer_e[k],
        ));
        q.push((
            format!("K0 = sigma_h/sigma_v at peer p = {:.0} Pa", peer_p[k]),
            interp_log(&p, &k0, peer_p[k]),
            peer_k0[k],
        ));
    }
    // The compressibility over the converged range: e(2 kPa) − e(100 kPa) on the σ_v axis.
    let first = (0..peer_p.len()).find(|&k| peer_conv[k] == 1.0).unwrap();
    let last = peer_p.len() - 1;
    q.push((
        format!("Delta e from sigma_v {:.0} to {:.0} Pa", peer_sv[first], peer_sv[last]),
        interp_log(&sv, &e, peer_sv[first]) - interp_log(&sv, &e, peer_sv[last]),
        peer_e[first] - peer_e[last],
    ));
    q
}

/// The comparison rows: per quantity, the mean of our realisations against the peer's single realisation, with
/// tolerance 3 σ √(1 + 1/n) — σ the std of our n realisations, standing in for the peer's unmeasured spread too
/// (difference of one peer draw and a mean of n draws of the same distribution).
fn comparison_rows(runs: &[(PathBuf, PathBuf)]) -> Vec<ComparisonRow> {
    let per_run: Vec<_> = runs.iter().map(|(e, p)| our_quantities(e, p)).collect();
    let n = per_run.len() as f64;
    (0..per_run[0].len())
        .map(|k| {
            let vals: Vec<f64> = per_run.iter().map(|q| q[k].1).collect();
            let mean = vals.iter().sum::<f64>() / n;
            let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            println!("{}: ours {:?} mean {mean:.5} sd {sd:.2e}", per_run[0][k].0, vals);
            let mut r = row(
                format!("{} (mean of {} runs)", per_run[0][k].0, runs.len()),
                mean,
                per_run[0][k].2,
                0.0,
            );
            r.tolerance = 3.0 * sd * (1.0 + 1.0 / n).sqrt();
            r.pass = r.difference.abs() <= r.tolerance;
            r
        })
        .collect()
}

fn stored_runs() -> Vec<(PathBuf, PathBuf)> {
    (0..REALISATIONS)
        .map(|k| {
            (
                dir().join(format!("granudem_e_p_r{k}.csv")),
                dir().join(format!("granudem_pour_r{k}.csv")),
            )
        })
        .collect()
}

#[test]
fn reference_compression_table() {
    let rows = comparison_rows(&stored_runs());
    let table = common::check_comparisons(&rows);
    insta::assert_snapshot!("reference_compression", table);
}

#[test]
#[ignore = "minutes in release: pour of 200000 steps then the servo compression of 555 grains at dt 1e-6 s"]
fn reference_compression_run() {
    let out = std::env::var("GRANUDEM_COMPRESSION_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|_| dir());
    let perturb = std::env::var("GRANUDEM_COMPRESSION_PERTURB")
        .ok()
        .map(|k| k.parse::<usize>().unwrap());
    let drag_time = match std::env::var("GRANUDEM_COMPRESSION_DRAG").as_deref() {
        Ok("none") => Some(f64::INFINITY),
        Ok(s) => Some(s.parse().expect("GRANUDEM_COMPRESSION_DRAG: none or tau in s")),
        Err(_) => None,
    };
    run(&out, perturb, drag_time);
    // This run alone against the peer, with the stored realisations' tolerances.
    let mut runs = stored_runs();
    runs[0] = (out.join("granudem_e_p.csv"), out.join("granudem_pour.csv"));
    println!("{}", granudem::reference::table(&comparison_rows(&runs)));
}

/// The stored realisation r0 (`scene.json` as given, no drag) is what this
/// code produces now, to the written digits: the comparison table is of the
/// current simulator, not of an older one (≈ 45 s in release).
#[test]
fn stored_run_r0_is_reproduced() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("reference_compression_r0");
    run(&out, None, Some(f64::INFINITY));
    for name in ["granudem_e_p", "granudem_pour"] {
        let fresh = std::fs::read_to_string(out.join(format!("{name}.csv"))).unwrap();
        let stored = std::fs::read_to_string(dir().join(format!("{name}_r0.csv"))).unwrap();
        assert_eq!(
            fresh, stored,
            "{name}: a fresh run differs from reference/compression/{name}_r0.csv"
        );
    }
}

/// Pours `scene.json` (grain `perturb` moved by 1e-9 m in x, if given) and
/// compresses it through the peer's measured pressures; writes
/// `granudem_pour.csv` and `granudem_e_p.csv` in `out`.
fn run(out: &Path, perturb: Option<usize>, drag_time: Option<f64>) {
    use granudem::calibrate::oedometer::{compress, Protocol};
    let started = std::time::Instant::now();
    std::fs::create_dir_all(out).unwrap();
    let scene = granudem::scene::Scene::load(&dir().join("scene.json")).unwrap();
    let mut world = scene.build().unwrap().world;
    world.ledger_enabled = false;
    // GRANUDEM_COMPRESSION_PERTURB=k moves grain k by 1e-9 m in x: another trajectory (realisation) of the same
    // preparation, the pour being chaotic; it measures the realisation spread that the tolerances need.
    if let Some(k) = perturb {
        world.particles.position[k].x += 1e-9;
    }
    // The instability guard (5% of a radius by default) is not physics: at 100 kPa with E = 1e8 Pa the mean
    // Hertz overlap is ~3% of R and the strongest chains carry several times the mean force.
    world.max_overlap_fraction = 0.15;
    let steps = (0.2 / world.dt).round() as u64;
    let mut stepper = granudem::step::Stepper::new();
    stepper.prime(&mut world).unwrap();
    for _ in 0..steps {
        stepper.step(&mut world).unwrap();
    }
    let p = &world.particles;
    let top = (0..p.len())
        .map(|i| p.position[i].z + p.radius[i])
        .fold(f64::MIN, f64::max);
    let ke = world.kinetic_energy();
    println!(
        "pour: top {:.4} mm, KE {ke:.3e} J, {:.1} s",
        top * 1e3,
        started.elapsed().as_secs_f64()
    );
    std::fs::write(
        out.join("granudem_pour.csv"),
        format!("top_m,ke_j\n{top:.9e},{ke:.3e}\n"),
    )
    .unwrap();
    // The peer's measured p (σ_v from the piston) in granudem's definition (σ_v the mean of piston and floor).
    let (ph, pr) = read_csv(&dir().join("e_p.csv"));
    let schedule_real: Vec<f64> = col(&ph, &pr, "p_Pa")
        .iter()
        .map(|p| p + weight_per_area() / 6.0)
        .collect();
    let protocol = Protocol {
        schedule_real,
        stress_scale: 1.0,
        inertial_number: 1e-3,
        pressure_tolerance: 0.01,
        unbalanced_force: 0.01,
        max_time_per_level: 0.05,
        interior_samples: 0,
        drag_time,
        drag_inertial_times: granudem::calibrate::oedometer::DRAG_INERTIAL_TIMES,
        level_inertial_times: None,
        gravity: world.gravity,
        window_inertial_times: 2.0,
        level_time_bound: 3.0,
        drift_fraction: 0.02,
    };
    let c = compress(&mut world, &protocol).unwrap();
    let mut csv = String::from(
        "target_pa,p_pa,sigma_v_pa,sigma_h_pa,p_love_weber_pa,e,coordination,inertial_number,unbalanced_force,\
         drag_stress_pa,converged,quasi_static,time_s\n",
    );
    for r in &c.curve {
        println!(
            "target {:.4e} p {:.4e} sv {:.4e} sh {:.4e} LW {:.4e} e {:.5} Z {:.2} I {:.1e} unb {:.1e} drag {:.2e} conv {} qs {} t {:.4}",
            r.target_pa, r.p_pa, r.sigma_v_pa, r.sigma_h_pa, r.p_love_weber_pa, r.e, r.coordination,
            r.inertial_number, r.unbalanced_force, r.drag_stress_pa, r.converged, r.quasi_static, r.time
        );
        csv.push_str(&format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.3},{:.3e},{:.3e},{:.3e},{},{},{:.5}\n",
            r.target_pa,
            r.p_pa,
            r.sigma_v_pa,
            r.sigma_h_pa,
            r.p_love_weber_pa,
            r.e,
            r.coordination,
            r.inertial_number,
            r.unbalanced_force,
            r.drag_stress_pa,
            r.converged as u8,
            r.quasi_static as u8,
            r.time
        ));
    }
    std::fs::write(out.join("granudem_e_p.csv"), csv).unwrap();
    println!(
        "drag tau {:.3e} s; total {:.1} s",
        c.drag_time,
        started.elapsed().as_secs_f64()
    );
}

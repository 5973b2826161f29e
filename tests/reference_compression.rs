//! reference/compression (see its README, "granudem comparison"): the LIGGGHTS servo-piston compression e(p) of 555 grains (hertz/tangential history,
//! μ = 0.5 between grains, μ = 0 on the walls, e = 0.5, E = 1e8 Pa, real gravity, dt = 1e-6 s).
//!
//! - `pour_scene_is_the_peers_packing`: `scene.json` builds the peer's initial packing exactly.
//! - `reference_compression_table` (fast, CI): compares the mean of granudem's 24 stored realisations
//!   (`reference/compression/granudem_e_p_r{0..23}.csv`, `granudem_pour_r{0..23}.csv`: r0 `scene.json`, r1..r23 one
//!   grain moved by 1e-9 m — other trajectories of the same preparation) with the mean of the peer's 16
//!   (`e_p.csv` and `liggghts_e_p_r{1..15}.csv`, `liggghts_pour_r{0..15}.csv`, the same grains moved), prints and
//!   snapshots the rounded table; `reference_compression_sees_two_percent` checks that its tolerance on e is below
//!   2 % of e at every level.
//! - `stored_run_r0_is_reproduced` (CI, ≈ 45 s): reruns r0 into the target's tmp dir and checks it is the stored
//!   `granudem_*_r0.csv` to the written digits, so the table is of the current code.
//! - `reference_compression_run` (`#[ignore]`, minutes): reruns granudem — the pour of `scene.json` (0.2 s), then
//!   `calibrate::oedometer::compress` at stress scale 1 (gravity not ramped) with a schedule equal to the peer's
//!   measured p = (σ_v,piston + 2σ_h)/3 of r0 plus W/(6A) (granudem's p is the sample's mean stress, which includes
//!   the weight's mean over the height) — and rewrites those CSVs:
//!   `cargo test --release --test reference_compression -- --ignored --nocapture`
//!   (`GRANUDEM_COMPRESSION_DRAG=none` disables the oedometer's background drag, as for the stored runs;
//!   `GRANUDEM_COMPRESSION_OUT=DIR` writes elsewhere than `reference/compression/`; `GRANUDEM_COMPRESSION_PERTURB=k`
//!   moves grain k; `reference/compression/granudem_realisations.sh` makes all 24).
//!
//! Conventions (reference/compression/README.md, "granudem comparison"): both codes compared at the piston's
//! vertical stress σ_v,piston, the variable the peer's servo holds; e uses V = π R_c² z_piston on both sides.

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

/// Realisations stored under reference/compression: r0 is the packing as given (`scene.json`; the peer's
/// `e_p.csv`), the others the same with one grain moved by 1e-9 m in x (granudem's `granudem_realisations.sh`
/// through GRANUDEM_COMPRESSION_PERTURB, the peer's `peer_realisations.sh`: realisation k moves the same grain on
/// both sides), granudem's all without the background drag. granudem's 24, the peer's 16 (a LIGGGHTS run takes
/// about three times as long).
const OURS: usize = 24;
const PEERS: usize = 16;

/// The vertical stresses on the piston the peer holds (its converged levels, 2–100 kPa), Pa.
const SIGMA_V: [f64; 6] = [2e3, 5e3, 1e4, 2e4, 5e4, 1e5];

/// One realisation's quantities, by name, from its e(σ_v,piston) records and its pour: e at each of `SIGMA_V`
/// and K0 = σ_h/σ_v at each but the first (interpolated in ln σ_v between the run's records: exact at the peer's converged levels),
/// Δe over 2 → 100 kPa, and the pour's highest top. Both codes in the peer's definitions (σ_v from the piston,
/// e from V = π R_c² z_piston).
fn quantities(sigma_v: &[f64], sigma_h: &[f64], e: &[f64], top_m: f64) -> Vec<(String, f64)> {
    let k0: Vec<f64> = sigma_v.iter().zip(sigma_h).map(|(v, h)| h / v).collect();
    let mut q = vec![("pour: highest top z_max [mm]".to_string(), top_m * 1e3)];
    for &sv in &SIGMA_V {
        q.push((format!("e at sigma_v,piston = {sv:.0} Pa"), interp_log(sigma_v, e, sv)));
    }
    // K0 from the second level on: at the first it records the approach (README, "K0 at the first level").
    for &sv in &SIGMA_V[1..] {
        q.push((
            format!("K0 = sigma_h/sigma_v at sigma_v = {sv:.0} Pa"),
            interp_log(sigma_v, &k0, sv),
        ));
    }
    let (lo, hi) = (SIGMA_V[0], SIGMA_V[SIGMA_V.len() - 1]);
    q.push((
        format!("Delta e from sigma_v {lo:.0} to {hi:.0} Pa"),
        interp_log(sigma_v, e, lo) - interp_log(sigma_v, e, hi),
    ));
    q
}

fn first_value(path: &Path, name: &str) -> f64 {
    let (h, r) = read_csv(path);
    col(&h, &r, name)[0]
}

/// Our realisation k (granudem_e_p_rK.csv, granudem_pour_rK.csv).
fn ours(k: usize) -> Vec<(String, f64)> {
    ours_in(
        &dir().join(format!("granudem_e_p_r{k}.csv")),
        &dir().join(format!("granudem_pour_r{k}.csv")),
    )
}

fn ours_in(e_p: &Path, pour: &Path) -> Vec<(String, f64)> {
    let (h, r) = read_csv(e_p);
    let top = first_value(pour, "top_m");
    quantities(
        &col(&h, &r, "sigma_piston_pa"),
        &col(&h, &r, "sigma_h_pa"),
        &col(&h, &r, "e"),
        top,
    )
}

/// The peer's realisation k (e_p.csv for r0, else liggghts_e_p_rK.csv; liggghts_pour_rK.csv).
fn peers(k: usize) -> Vec<(String, f64)> {
    let name = if k == 0 {
        "e_p.csv".to_string()
    } else {
        format!("liggghts_e_p_r{k}.csv")
    };
    let (h, r) = read_csv(&dir().join(name));
    let top = first_value(&dir().join(format!("liggghts_pour_r{k}.csv")), "top_m");
    quantities(
        &col(&h, &r, "sigma_v_piston_Pa"),
        &col(&h, &r, "sigma_h_Pa"),
        &col(&h, &r, "e"),
        top,
    )
}

fn mean_sd(vals: &[f64]) -> (f64, f64) {
    let n = vals.len() as f64;
    let mean = vals.iter().sum::<f64>() / n;
    (
        mean,
        (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

/// The comparison rows: per quantity, the mean of our realisations against the mean of the peer's, with
/// tolerance 3 √(s_ours²/n_ours + s_peer²/n_peer) (the difference of two means of independent realisations).
fn comparison_rows(ours: &[Vec<(String, f64)>], peers: &[Vec<(String, f64)>]) -> Vec<ComparisonRow> {
    (0..ours[0].len())
        .map(|k| {
            let name = &ours[0][k].0;
            let a: Vec<f64> = ours.iter().map(|q| q[k].1).collect();
            let b: Vec<f64> = peers.iter().map(|q| q[k].1).collect();
            let ((ma, sa), (mb, sb)) = (mean_sd(&a), mean_sd(&b));
            println!(
                "{name}: ours {ma:.5} sd {sa:.2e} (n {}), peer {mb:.5} sd {sb:.2e} (n {})",
                a.len(),
                b.len()
            );
            let mut r = row(format!("{name} (means of {} and {})", a.len(), b.len()), ma, mb, 0.0);
            r.peer = format!("liggghts 3.8, {} realisations", b.len());
            r.tolerance = 3.0 * (sa * sa / a.len() as f64 + sb * sb / b.len() as f64).sqrt();
            r.pass = r.difference.abs() <= r.tolerance;
            r
        })
        .collect()
}

fn stored_rows() -> Vec<ComparisonRow> {
    let o: Vec<_> = (0..OURS).map(ours).collect();
    let p: Vec<_> = (0..PEERS).map(peers).collect();
    comparison_rows(&o, &p)
}

/// The comparison can see a 2 % bias in e: at every level the tolerance on e is below 2 % of the peer's e.
#[test]
fn reference_compression_sees_two_percent() {
    for r in stored_rows().iter().filter(|r| r.quantity.starts_with("e at")) {
        assert!(
            r.tolerance < 0.02 * r.peer_value,
            "{}: tolerance {:.4} is not below 2 % of e ({:.4})",
            r.quantity,
            r.tolerance,
            0.02 * r.peer_value
        );
    }
}

#[test]
fn reference_compression_table() {
    let rows = stored_rows();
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
    let inertial_number = std::env::var("GRANUDEM_COMPRESSION_INERTIAL")
        .map(|s| {
            s.parse()
                .expect("GRANUDEM_COMPRESSION_INERTIAL: the approach's inertial number")
        })
        .unwrap_or(1e-3);
    run(&out, perturb, drag_time, inertial_number);
    // This run's quantities (the comparison with the peer is `reference_compression_table`'s, on the stored
    // realisations).
    for (name, v) in ours_in(&out.join("granudem_e_p.csv"), &out.join("granudem_pour.csv")) {
        println!("{name}: {v:.5}");
    }
}

/// The stored realisation r0 (`scene.json` as given, no drag) is what this
/// code produces now, to the written digits: the comparison table is of the
/// current simulator, not of an older one (≈ 45 s in release).
#[test]
fn stored_run_r0_is_reproduced() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("reference_compression_r0");
    run(&out, None, Some(f64::INFINITY), 1e-3);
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
fn run(out: &Path, perturb: Option<usize>, drag_time: Option<f64>, inertial_number: f64) {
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
        inertial_number,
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
        "target_pa,p_pa,sigma_v_pa,sigma_h_pa,sigma_piston_pa,p_love_weber_pa,e,coordination,inertial_number,unbalanced_force,\
         drag_stress_pa,converged,quasi_static,time_s\n",
    );
    for r in &c.curve {
        println!(
            "target {:.4e} p {:.4e} sv {:.4e} sh {:.4e} piston {:.4e} LW {:.4e} e {:.5} Z {:.2} I {:.1e} unb {:.1e} drag {:.2e} conv {} qs {} t {:.4}",
            r.target_pa, r.p_pa, r.sigma_v_pa, r.sigma_h_pa, r.sigma_piston_pa, r.p_love_weber_pa, r.e, r.coordination,
            r.inertial_number, r.unbalanced_force, r.drag_stress_pa, r.converged, r.quasi_static, r.time
        );
        csv.push_str(&format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6},{:.3},{:.3e},{:.3e},{:.3e},{},{},{:.5}\n",
            r.target_pa,
            r.p_pa,
            r.sigma_v_pa,
            r.sigma_h_pa,
            r.sigma_piston_pa,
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

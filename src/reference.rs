//! Comparisons of granudem with the stored outputs of the peer codes
//! (YADE, LIGGGHTS, LAMMPS) under `reference/` (SPEC §R, issue 5).
//!
//! Each scene folder holds the peer decks, their CSV outputs and the
//! `scene*.json` that granudem runs. The functions here run granudem on
//! those scenes, reduce both sides with the same definitions (the peers'
//! `postprocess.py`), and return one [`ComparisonRow`] per compared
//! quantity with its metric and tolerance. The tolerances say how close the
//! two must be *given the known differences of convention* (documented in
//! each scene's `README.md`, "granudem comparison"); none is widened to
//! hide a disagreement.
//!
//! [`comparisons`] is the check family of `granudem validate`; the tests
//! `tests/reference_<scene>.rs` assert every row and snapshot the rounded
//! table ([`table`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::contact::lammps_viscoelastic::gamma_n_from_lammps_eta0;
use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::step::Stepper;
use crate::world::World;

/// One compared quantity.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ComparisonRow {
    /// Scene folder under `reference/`.
    pub scene: String,
    /// What is compared (with its unit).
    pub quantity: String,
    /// Peer run (code and variant), or `closed form`.
    pub peer: String,
    /// How `difference` is formed from the two values.
    pub metric: String,
    pub granudem: f64,
    pub peer_value: f64,
    /// The metric's value (signed where it has a sign).
    pub difference: f64,
    /// Largest |difference| accepted.
    pub tolerance: f64,
    pub pass: bool,
}

/// How a difference is formed.
#[derive(Debug, Clone, Copy)]
enum Metric {
    /// (granudem − peer)/|peer|.
    Rel,
    /// granudem − peer, in the quantity's unit.
    Abs,
    /// (granudem − peer)/scale (named), e.g. a curve's deviation over its peak.
    Scaled(f64, &'static str),
}

fn row(
    scene: &str,
    quantity: impl Into<String>,
    peer: impl Into<String>,
    metric: Metric,
    granudem: f64,
    peer_value: f64,
    tolerance: f64,
) -> ComparisonRow {
    let (difference, name) = match metric {
        Metric::Rel => ((granudem - peer_value) / peer_value.abs(), "rel".to_string()),
        Metric::Abs => (granudem - peer_value, "abs".to_string()),
        Metric::Scaled(s, n) => ((granudem - peer_value) / s, format!("/{n}")),
    };
    ComparisonRow {
        scene: scene.into(),
        quantity: quantity.into(),
        peer: peer.into(),
        metric: name,
        granudem,
        peer_value,
        difference,
        tolerance,
        pass: difference.abs() <= tolerance,
    }
}

/// A curve comparison row: `deviation` is already the metric (max or RMS
/// of the pointwise difference over a scale), `granudem`/`peer` columns
/// hold the two curves' peaks for orientation.
#[allow(clippy::too_many_arguments)]
fn curve_row(
    scene: &str,
    quantity: impl Into<String>,
    peer: impl Into<String>,
    metric: &str,
    granudem: f64,
    peer_value: f64,
    deviation: f64,
    tolerance: f64,
) -> ComparisonRow {
    ComparisonRow {
        scene: scene.into(),
        quantity: quantity.into(),
        peer: peer.into(),
        metric: metric.into(),
        granudem,
        peer_value,
        difference: deviation,
        tolerance,
        pass: deviation.abs() <= tolerance,
    }
}

/// The `reference/` folder of this source tree.
pub fn reference_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("reference")
}

/// A CSV file as named columns of text.
struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn read(path: &Path) -> Result<Csv> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = lines
            .next()
            .ok_or_else(|| Error::Failed(format!("{}: empty CSV", path.display())))?
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
            .collect();
        Ok(Csv { header, rows })
    }
    fn index(&self, name: &str) -> Result<usize> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::Failed(format!("CSV has no column `{name}` (has {:?})", self.header)))
    }
    /// Column `name` as numbers (`nan`, `inf` and empty cells as NaN / ∞).
    fn column(&self, name: &str) -> Result<Vec<f64>> {
        let k = self.index(name)?;
        Ok(self
            .rows
            .iter()
            .map(|r| parse(r.get(k).map(|s| s.as_str()).unwrap_or("")))
            .collect())
    }
    /// Row whose first columns equal `key` (as text).
    fn find(&self, key: &[&str]) -> Option<&Vec<String>> {
        self.rows.iter().find(|r| {
            key.iter()
                .enumerate()
                .all(|(k, v)| r.get(k).map(|s| s.as_str()) == Some(*v))
        })
    }
    fn value(&self, key: &[&str], column: &str) -> Result<f64> {
        let k = self.index(column)?;
        let r = self
            .find(key)
            .ok_or_else(|| Error::Failed(format!("CSV has no row {key:?}")))?;
        Ok(parse(&r[k]))
    }
}

fn parse(s: &str) -> f64 {
    match s {
        "inf" => f64::INFINITY,
        "-inf" => f64::NEG_INFINITY,
        "" | "nan" | "-" => f64::NAN,
        _ => s.parse().unwrap_or(f64::NAN),
    }
}

fn load_scene(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::input(path.display().to_string(), "(as written)", e.to_string()))
}

fn build(scene: &Value, origin: &str) -> Result<World> {
    let s = Scene::from_json(&scene.to_string(), origin)?;
    Ok(s.build()?.world)
}

/// Every comparison. `quick` skips nothing that is cheap: all of them run
/// in seconds except the full settle runs, which are never part of this
/// (see [`settle_cylinder_runs`]).
pub fn comparisons(quick: bool) -> Result<Vec<ComparisonRow>> {
    let mut rows = hertz_impact()?;
    rows.extend(viscoelastic_sweep(quick)?);
    rows.extend(billiard()?);
    rows.extend(settle_cylinder_packing()?);
    Ok(rows)
}

/// The table as text, numbers to 3 significant figures (differences below
/// 1e-10 in magnitude printed as `<1e-10`, below round-off they are not
/// reproducible across builds), for snapshots.
pub fn table(rows: &[ComparisonRow]) -> String {
    let mut s =
        String::from("scene | quantity | peer | metric | granudem | peer value | difference | tolerance | pass\n");
    let g = |x: f64| {
        if x.is_nan() {
            "nan".to_string()
        } else if x == 0.0 {
            "0".to_string()
        } else {
            format!("{x:.2e}")
        }
    };
    for r in rows {
        let d = if r.difference.abs() < 1e-10 {
            "<1e-10".to_string()
        } else {
            g(r.difference)
        };
        s.push_str(&format!(
            "{} | {} | {} | {} | {} | {} | {} | {} | {}\n",
            r.scene,
            r.quantity,
            r.peer,
            r.metric,
            g(r.granudem),
            g(r.peer_value),
            d,
            g(r.tolerance),
            if r.pass { "pass" } else { "FAIL" }
        ));
    }
    s
}

// ---------------------------------------------------------------- hertz_impact

/// One sample per step of a single-sphere run: (step, z, v_z, h, F_z).
type Sample = (u64, f64, f64, f64, f64);

fn run_impact(scene: &Value, origin: &str) -> Result<(Vec<Sample>, f64)> {
    let mut world = build(scene, origin)?;
    let dt = world.dt;
    let r = world.particles.radius[0];
    let steps = (scene["time"]["duration"].as_f64().unwrap_or(0.0) / dt).round() as u64;
    let mut stepper = Stepper::new();
    stepper.prime(&mut world)?;
    let mut out = Vec::with_capacity(steps as usize + 1);
    let sample = |w: &World| {
        let z = w.particles.position[0].z;
        (
            w.step,
            z,
            w.particles.velocity[0].z,
            (r - z).max(0.0),
            w.particles.force[0].z,
        )
    };
    out.push(sample(&world));
    for _ in 0..steps {
        stepper.step(&mut world)?;
        out.push(sample(&world));
    }
    Ok((out, dt))
}

/// The summary of `hertz_impact/postprocess.py`: peak overlap (parabola
/// through the three samples around the largest), contact duration between
/// interpolated zero crossings of R − z, largest force, final speed.
fn impact_summary(t: &[f64], h_signed: &[f64], h: &[f64], f: &[f64], vz_last: f64, v0: f64) -> [f64; 4] {
    let (mut t0, mut t1) = (None, None);
    for k in 1..t.len() {
        if h_signed[k - 1] <= 0.0 && 0.0 < h_signed[k] && t0.is_none() {
            t0 = Some(t[k - 1] + (t[k] - t[k - 1]) * (-h_signed[k - 1]) / (h_signed[k] - h_signed[k - 1]));
        }
        if h_signed[k - 1] > 0.0 && 0.0 >= h_signed[k] && t0.is_some() {
            t1 = Some(t[k - 1] + (t[k] - t[k - 1]) * h_signed[k - 1] / (h_signed[k - 1] - h_signed[k]));
        }
    }
    let kmax = (0..h.len()).fold(0, |b, k| if h[k] > h[b] { k } else { b });
    let hpk = if kmax > 0 && kmax + 1 < h.len() {
        let (a, b, c) = (h[kmax - 1], h[kmax], h[kmax + 1]);
        let den = a - 2.0 * b + c;
        if den != 0.0 {
            b - (a - c).powi(2) / (8.0 * den)
        } else {
            b
        }
    } else {
        h[kmax]
    };
    let tc = match (t0, t1) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    [hpk, tc, f.iter().cloned().fold(f64::MIN, f64::max), vz_last.abs() / v0]
}

/// Elastic Hertz impact on a plane against YADE, LIGGGHTS and LAMMPS (all
/// three integrate the identical discrete system): the curves z(t), F(t),
/// v_z(t) step by step and the summary h_max, t_c, e; both laws.
pub fn hertz_impact() -> Result<Vec<ComparisonRow>> {
    const SCENE: &str = "hertz_impact";
    let dir = reference_dir().join(SCENE);
    let mut rows = Vec::new();
    let summary = Csv::read(&dir.join("summary.csv"))?;
    let h_th = summary.value(&["closed_form"], "h_max_m")?;
    let tc_th = summary.value(&["closed_form"], "t_c_s")?;
    let f_th = summary.value(&["closed_form"], "f_max_N")?;
    for (file, law) in [
        ("scene.json", "hertz_history"),
        ("scene_oquendo_munoz.json", "oquendo_munoz_2008"),
    ] {
        let scene = load_scene(&dir.join(file))?;
        let (ours, dt) = run_impact(&scene, file)?;
        let r = 1.0e-3;
        let v0 = 1.0;
        let t: Vec<f64> = ours.iter().map(|s| s.0 as f64 * dt).collect();
        let hs: Vec<f64> = ours.iter().map(|s| r - s.1).collect();
        let h: Vec<f64> = ours.iter().map(|s| s.3).collect();
        let f: Vec<f64> = ours.iter().map(|s| s.4).collect();
        let mine = impact_summary(&t, &hs, &h, &f, ours.last().map(|s| s.2).unwrap_or(0.0), v0);
        for peer in ["liggghts", "lammps", "yade"] {
            let csv = Csv::read(&dir.join(format!("{peer}.csv")))?;
            let (pt, pz, pv, pf) = (
                csv.column("t_s")?,
                csv.column("z_m")?,
                csv.column("vz_m_per_s")?,
                csv.column("fn_N")?,
            );
            let (mut dz, mut dv, mut df) = (0.0f64, 0.0f64, 0.0f64);
            for k in 0..pt.len() {
                let step = (pt[k] / dt).round() as usize;
                let Some(s) = ours.get(step) else { continue };
                dz = dz.max((s.1 - pz[k]).abs());
                dv = dv.max((s.2 - pv[k]).abs());
                df = df.max((s.4 - pf[k]).abs());
            }
            let who = format!("{peer} ({law})");
            // Value columns of curve rows: the peaks (z, F) and the last sample (v).
            let peer_fmax = pf.iter().cloned().fold(f64::MIN, f64::max);
            let (v_ours, v_peer) = (ours.last().map(|s| s.2).unwrap_or(f64::NAN), pv[pv.len() - 1]);
            // Same discrete system: round-off, plus the 10 digits the force is stored with.
            rows.push(curve_row(
                SCENE,
                "z(t) max|dz|/h_max",
                &who,
                "max/h_max",
                mine[0],
                summary.value(&[peer], "h_max_m")?,
                dz / h_th,
                1e-9,
            ));
            rows.push(curve_row(
                SCENE,
                "F(t) max|dF|/F_max",
                &who,
                "max/F_max",
                mine[2],
                peer_fmax,
                df / f_th,
                1e-8,
            ));
            if peer != "yade" {
                // YADE writes the leapfrog half-step velocity.
                rows.push(curve_row(
                    SCENE,
                    "v(t) max|dv|/v0",
                    &who,
                    "max/v0",
                    v_ours,
                    v_peer,
                    dv / v0,
                    1e-9,
                ));
            }
            let ph = summary.value(&[peer], "h_max_m")?;
            let ptc = summary.value(&[peer], "t_c_s")?;
            let pe = summary.value(&[peer], "e")?;
            rows.push(row(SCENE, "h_max [m]", &who, Metric::Rel, mine[0], ph, 1e-6));
            rows.push(row(SCENE, "t_c [s]", &who, Metric::Rel, mine[1], ptc, 1e-6));
            rows.push(row(SCENE, "e", &who, Metric::Abs, mine[3], pe, 1e-6));
        }
        let who = format!("closed form ({law})");
        rows.push(row(SCENE, "h_max [m]", &who, Metric::Rel, mine[0], h_th, 1e-4));
        rows.push(row(SCENE, "t_c [s]", &who, Metric::Rel, mine[1], tc_th, 1e-4));
    }
    Ok(rows)
}

// ---------------------------------------------------------- viscoelastic_sweep

/// Restitution of LAMMPS `damping viscoelastic` (η0 = 1e8, 1e9; with and
/// without `limit_damping`; 9 speeds over two decades) against the paper's
/// law with γn = η0 √R* (§M10), same dt and number of steps: |Δe| ≤ 1e-6.
/// `quick` keeps the two end speeds of each series.
pub fn viscoelastic_sweep(quick: bool) -> Result<Vec<ComparisonRow>> {
    const SCENE: &str = "viscoelastic_sweep";
    let dir = reference_dir().join(SCENE);
    let template = load_scene(&dir.join("scene.json"))?;
    let csv = Csv::read(&dir.join("restitution.csv"))?;
    let (v0s, etas, lds, es) = (
        csv.column("v0_m_per_s")?,
        csv.column("eta0_per_m_s")?,
        csv.column("limit_damping")?,
        csv.column("e_lammps")?,
    );
    let mut rows = Vec::new();
    for k in 0..v0s.len() {
        let (v0, eta0, ld) = (v0s[k], etas[k], lds[k] != 0.0);
        if quick && !(v0 == 0.01 || v0 == 1.0) {
            continue;
        }
        let e = viscoelastic_restitution(&template, v0, eta0, ld)?;
        rows.push(row(
            SCENE,
            format!("e(v0 = {v0} m/s)"),
            format!("lammps eta0 = {eta0:e}{}", if ld { " limit_damping" } else { "" }),
            Metric::Abs,
            e,
            es[k],
            1e-6,
        ));
    }
    Ok(rows)
}

/// e of one head-on collision of the sweep, run as the LAMMPS deck: gap
/// 50 v0 dt, 50 + 3·3.3e-5 v0^{-1/5}/dt steps, e = (v_z2 − v_z1)/v0.
pub fn viscoelastic_restitution(template: &Value, v0: f64, eta0: f64, clamp: bool) -> Result<f64> {
    let mut s = template.clone();
    let dt = s["time"]["dt"].as_f64().unwrap_or(2e-8);
    let radius = s["particles"][0]["source"]["particles"][0]["radius"]
        .as_f64()
        .unwrap_or(1e-3);
    let r_star = 0.5 * radius;
    let gap = v0 * 50.0 * dt;
    let steps = (50.0 + 3.0 * 3.3e-5 * v0.powf(-0.2) / dt).round() as u64;
    s["contact"]["gamma_n"] = json!(gamma_n_from_lammps_eta0(eta0, r_star));
    s["contact"]["clamp"] = json!(clamp);
    s["particles"][0]["source"]["particles"][0]["velocity"] = json!([0.0, 0.0, 0.5 * v0]);
    s["particles"][0]["source"]["particles"][1]["velocity"] = json!([0.0, 0.0, -0.5 * v0]);
    s["particles"][0]["source"]["particles"][1]["position"] = json!([0.0, 0.0, 2.0 * radius + gap]);
    s["time"]["duration"] = json!(steps as f64 * dt);
    let mut world = build(&s, "viscoelastic_sweep/scene.json")?;
    let mut stepper = Stepper::new();
    stepper.prime(&mut world)?;
    for _ in 0..steps {
        stepper.step(&mut world)?;
    }
    let v = &world.particles.velocity;
    Ok((v[1].z - v[0].z) / v0)
}

// -------------------------------------------------------------------- billiard

/// Samples every 200 steps: (t, x, v_x, ω_y).
type Shot = Vec<[f64; 4]>;

fn run_billiard(scene: &Value) -> Result<Shot> {
    let mut world = build(scene, "billiard/scene.json")?;
    let steps = (scene["time"]["duration"].as_f64().unwrap_or(1.0) / world.dt).round() as u64;
    let mut stepper = Stepper::new();
    stepper.prime(&mut world)?;
    let dt = world.dt;
    let take = |w: &World| {
        let p = &w.particles;
        [
            w.step as f64 * dt,
            p.position[0].x,
            p.velocity[0].x,
            p.angular_velocity[0].y,
        ]
    };
    let mut out = vec![take(&world)];
    for _ in 0..steps {
        stepper.step(&mut world)?;
        if world.step % 200 == 0 {
            out.push(take(&world));
        }
    }
    Ok(out)
}

/// `billiard/postprocess.py`: end of sliding (first sample with
/// |v_x − R ω_y| < 1e-3 u0), v_x there, stop (first later sample with
/// |v_x| < 1e-4 m/s), final x.
fn shot_summary(s: &Shot) -> [f64; 4] {
    let (r, u0) = (5.0e-3, 4.0);
    let (mut t1, mut v1, mut ts) = (f64::NAN, f64::NAN, f64::NAN);
    for q in s {
        if t1.is_nan() && (q[2] - r * q[3]).abs() < 1e-3 * u0 {
            t1 = q[0];
            v1 = q[2];
        }
        if !t1.is_nan() && ts.is_nan() && q[2].abs() < 1e-4 {
            ts = q[0];
        }
    }
    [t1, v1, ts, s.last().map(|q| q[1]).unwrap_or(f64::NAN)]
}

/// Draw shot against LIGGGHTS (cdt and no rolling resistance, tangential
/// damping on and off) and LAMMPS (no rolling resistance): RMS of the curve
/// differences x(t), v_x(t), ω_y(t) over the 2 ms samples, and the summary
/// quantities.
pub fn billiard() -> Result<Vec<ComparisonRow>> {
    const SCENE: &str = "billiard";
    let dir = reference_dir().join(SCENE);
    let template = load_scene(&dir.join("scene.json"))?;
    let mut rows = Vec::new();
    let runs: [(&str, f64, bool); 6] = [
        ("liggghts_cdt_tdoff", 0.05, false),
        ("liggghts_cdt_tdon", 0.05, true),
        ("liggghts_off_tdoff", 0.0, false),
        ("liggghts_off_tdon", 0.0, true),
        ("lammps_xgt0.0", 0.0, false),
        ("lammps_xgt1.0", 0.0, false),
    ];
    let mut cache: HashMap<(u64, bool), Shot> = HashMap::new();
    for (peer, mu_r, td) in runs {
        let key = (mu_r.to_bits(), td);
        if !cache.contains_key(&key) {
            let mut s = template.clone();
            s["contact"]["mu_r"] = json!(mu_r);
            s["contact"]["tangential_damping"] = json!(td);
            cache.insert(key, run_billiard(&s)?);
        }
        let ours = &cache[&key];
        let csv = Csv::read(&dir.join(format!("{peer}.csv")))?;
        let (pt, px, pv, pw) = (
            csv.column("t_s")?,
            csv.column("x_m")?,
            csv.column("vx_m_per_s")?,
            csv.column("omega_y_rad_per_s")?,
        );
        let mut acc = [0.0f64; 3];
        let mut n = 0usize;
        let mut peer_shot: Shot = Vec::new();
        for k in 0..pt.len() {
            let idx = (pt[k] / 2.0e-3).round() as usize;
            let Some(q) = ours.get(idx) else { continue };
            acc[0] += (q[1] - px[k]).powi(2);
            acc[1] += (q[2] - pv[k]).powi(2);
            acc[2] += (q[3] - pw[k]).powi(2);
            n += 1;
            peer_shot.push([pt[k], px[k], pv[k], pw[k]]);
        }
        let rms = acc.map(|a| (a / n.max(1) as f64).sqrt());
        let who = format!("{peer} (mu_r {mu_r}, tangential_damping {td})");
        let x_scale = px.iter().cloned().fold(0.0f64, |a, b| a.max(b.abs()));
        let tol = if peer.starts_with("liggghts") {
            TOL_SAME_LAW
        } else {
            TOL_LAMMPS
        };
        // Value columns of curve rows: the two curves' last samples.
        let (lo, lp) = (ours[ours.len() - 1], peer_shot[peer_shot.len() - 1]);
        rows.push(curve_row(
            SCENE,
            "x(t) RMS dx / max|x|",
            &who,
            "rms/max|x|",
            lo[1],
            lp[1],
            rms[0] / x_scale,
            tol[0],
        ));
        rows.push(curve_row(
            SCENE,
            "v_x(t) RMS dv / v0",
            &who,
            "rms/v0",
            lo[2],
            lp[2],
            rms[1] / 1.0,
            tol[1],
        ));
        rows.push(curve_row(
            SCENE,
            "omega_y(t) RMS dw / |w0|",
            &who,
            "rms/|w0|",
            lo[3],
            lp[3],
            rms[2] / 600.0,
            tol[2],
        ));
        let a = shot_summary(ours);
        let b = shot_summary(&peer_shot);
        rows.push(row(SCENE, "t slide end [s]", &who, Metric::Abs, a[0], b[0], 4.0e-3));
        rows.push(row(
            SCENE,
            "v_x after slide [m/s]",
            &who,
            Metric::Scaled(1.0, "v0"),
            a[1],
            b[1],
            tol[3],
        ));
        if !b[2].is_nan() {
            rows.push(row(SCENE, "t stop [s]", &who, Metric::Abs, a[2], b[2], 4.0e-3));
        }
        rows.push(row(SCENE, "x final [m]", &who, Metric::Rel, a[3], b[3], tol[4]));
    }
    Ok(rows)
}

/// Tolerances of the billiard rows against LIGGGHTS (the same law):
/// x RMS / max|x|, v RMS / v0, ω RMS / ω0, Δv1 / v0, x_final relative.
const TOL_SAME_LAW: [f64; 5] = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3];
/// Against LAMMPS (no rolling resistance; lever arm R instead of R − h/2,
/// history rescaled on rotation, tangential damping inside the Coulomb cap:
/// O(h/R) = 1e-3 effects on the torques, and an undamped or damped spring
/// oscillation after the slide).
const TOL_LAMMPS: [f64; 5] = [1e-2, 1e-2, 1e-2, 1e-2, 1e-2];

// ------------------------------------------------------------- settle_cylinder

/// The settle scene's law, materials and container around an explicit
/// list of particles (`x,y,z,r` CSV).
fn settle_scene(particles_csv: &Path, duration: f64) -> Result<Value> {
    let dir = reference_dir().join("settle_cylinder");
    let mut s = load_scene(&dir.join("scene.json"))?;
    let csv = Csv::read(particles_csv)?;
    let (x, y, z, r) = (csv.column("x")?, csv.column("y")?, csv.column("z")?, csv.column("r")?);
    let list: Vec<Value> = (0..x.len())
        .map(|k| json!({"position": [x[k], y[k], z[k]], "radius": r[k]}))
        .collect();
    s["particles"] =
        json!([{"material": "grain", "source": {"kind": "explicit", "particles": list, "allow_overlap": true}}]);
    s["time"]["duration"] = json!(duration);
    Ok(s)
}

/// Observables of `settle_cylinder/postprocess.py` computed by granudem on
/// a world whose forces have been evaluated.
#[derive(Debug, Clone, Copy)]
pub struct PackingStats {
    pub phi_interior: f64,
    pub phi_bulk: f64,
    pub h_top: f64,
    pub h_95: f64,
    pub h_mean: f64,
    pub z_pp: f64,
    pub z_pp_interior: f64,
    pub z_with_walls: f64,
}

impl PackingStats {
    fn get(&self, name: &str) -> f64 {
        match name {
            "phi_interior" => self.phi_interior,
            "phi_bulk" => self.phi_bulk,
            "H_top" => self.h_top,
            "H_95" => self.h_95,
            "H_mean" => self.h_mean,
            "Z_pp" => self.z_pp,
            "Z_pp_interior" => self.z_pp_interior,
            _ => self.z_with_walls,
        }
    }
}

/// Quasi-random samples for φ_interior (granudem's interior estimator).
pub const INTERIOR_SAMPLES: usize = 400_000;

/// The peers' definitions with granudem's observables: coordination and
/// bed height from [`crate::observe::observe`], φ_interior from
/// [`crate::observe::interior_void_ratio`] on the peers' region
/// (r ≤ 16 mm, 4 ≤ z ≤ 20 mm: granudem's 2d margins with the top of the
/// sample put at 24 mm), heights and the interior coordination here.
pub fn packing_stats(world: &World, stepper: &Stepper) -> PackingStats {
    let obs = crate::observe::observe(world, stepper, 0);
    let p = &world.particles;
    let n = p.len();
    let f = &stepper.forces;
    let pairs = f.pair.iter().filter(|r| r.touching()).count();
    let e_int = crate::observe::interior_void_ratio(world, 0.024, INTERIOR_SAMPLES).unwrap_or(f64::NAN);
    let c = world.container.expect("settle scene has a container");
    let inside = |i: usize| {
        let x = p.position[i];
        ((x.x - c.axis_x).powi(2) + (x.y - c.axis_y).powi(2)).sqrt() <= 0.016 && (0.004..=0.020).contains(&x.z)
    };
    let mut count = vec![0u32; n];
    for (k, r) in f.pair.iter().enumerate() {
        if r.touching() {
            let [i, j] = world.neighbours.pairs[k];
            count[i as usize] += 1;
            count[j as usize] += 1;
        }
    }
    let interior: Vec<usize> = (0..n).filter(|&i| inside(i)).collect();
    let z_int = interior.iter().map(|&i| count[i] as f64).sum::<f64>() / interior.len().max(1) as f64;
    let mut zs: Vec<f64> = p.position.iter().map(|x| x.z).collect();
    zs.sort_by(f64::total_cmp);
    let rank = 0.95 * (n as f64 - 1.0);
    let (lo, frac) = (rank.floor() as usize, rank - rank.floor());
    let h_95 = zs[lo] + frac * (zs[(lo + 1).min(n - 1)] - zs[lo]);
    let h_top = obs.bed_height + c.floor_z;
    PackingStats {
        phi_interior: 1.0 / (1.0 + e_int),
        phi_bulk: p.solid_volume() / (std::f64::consts::PI * c.radius * c.radius * obs.bed_height),
        h_top,
        h_95,
        h_mean: zs.iter().sum::<f64>() / n as f64,
        z_pp: 2.0 * pairs as f64 / n as f64,
        z_pp_interior: z_int,
        z_with_walls: obs.coordination,
    }
}

const SETTLE_QUANTITIES: [&str; 8] = [
    "phi_interior",
    "phi_bulk",
    "H_top",
    "H_95",
    "H_mean",
    "Z_pp",
    "Z_pp_interior",
    "Z_with_walls",
];

/// granudem's observables on the stored final LIGGGHTS packing (seed 1)
/// against the values LIGGGHTS's post-processing found for it: the same
/// positions, so only the estimators differ (exact counts and heights;
/// φ_interior by quasi-random sampling against an exact cut).
pub fn settle_cylinder_packing() -> Result<Vec<ComparisonRow>> {
    const SCENE: &str = "settle_cylinder";
    let dir = reference_dir().join(SCENE);
    let scene = settle_scene(&dir.join("final_liggghts_N4893_seed1.csv"), 0.0)?;
    let mut world = build(&scene, "settle_cylinder/scene.json")?;
    let mut stepper = Stepper::new();
    stepper.prime(&mut world)?;
    let ours = packing_stats(&world, &stepper);
    let stats = Csv::read(&dir.join("settle_stats.csv"))?;
    let mut rows = Vec::new();
    for q in SETTLE_QUANTITIES {
        let peer = stats.value(&["liggghts", "4893", "1"], q)?;
        // Contacts and heights are exact functions of the stored positions;
        // φ_interior: quasi-Monte Carlo error of INTERIOR_SAMPLES points.
        let (metric, tol) = match q {
            "phi_interior" => (Metric::Abs, 1e-3),
            _ => (Metric::Rel, 1e-5),
        };
        rows.push(row(
            SCENE,
            format!("{q} of the stored final packing"),
            "liggghts seed 1 (postprocess.py)",
            metric,
            ours.get(q),
            peer,
            tol,
        ));
    }
    Ok(rows)
}

/// Full settle runs (N = 4893, 60000 steps of 1e-5 s from the stored
/// initial positions of `seeds`), compared per quantity by the difference
/// of granudem's mean from each peer's mean in units of the pooled
/// seed-to-seed std (tolerance 3). Minutes per seed: not part of
/// [`comparisons`]; `cargo test --release --test reference_settle_cylinder
/// -- --ignored`.
pub fn settle_cylinder_runs(seeds: &[u32], steps: u64) -> Result<Vec<ComparisonRow>> {
    const SCENE: &str = "settle_cylinder";
    let dir = reference_dir().join(SCENE);
    let mut per_seed = Vec::new();
    for &seed in seeds {
        let scene = settle_scene(
            &dir.join(format!("positions_N4893_seed{seed}.csv")),
            steps as f64 * 1e-5,
        )?;
        let mut world = build(&scene, "settle_cylinder/scene.json")?;
        let mut stepper = Stepper::new();
        stepper.prime(&mut world)?;
        for _ in 0..steps {
            stepper.step(&mut world)?;
        }
        per_seed.push(packing_stats(&world, &stepper));
    }
    let summary = Csv::read(&dir.join("settle_summary.csv"))?;
    let mut rows = Vec::new();
    let n = per_seed.len() as f64;
    for q in SETTLE_QUANTITIES {
        let vals: Vec<f64> = per_seed.iter().map(|s| s.get(q)).collect();
        let mean = vals.iter().sum::<f64>() / n;
        let var = if vals.len() > 1 {
            vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        for peer in ["liggghts", "lammps"] {
            let key = [peer, "4893", "3", q];
            let r = summary
                .find(&key)
                .ok_or_else(|| Error::Failed(format!("settle_summary.csv has no row {key:?}")))?;
            let (pm, ps) = (parse(&r[4]), parse(&r[5]));
            // Pooled std of the peer's 3 seeds and ours (ours alone has no
            // spread when one seed is run).
            let pooled = if vals.len() > 1 {
                ((2.0 * ps * ps + (n - 1.0) * var) / (2.0 + n - 1.0)).sqrt()
            } else {
                ps
            };
            rows.push(row(
                SCENE,
                format!("{q} mean of {} seed(s), {steps} steps", vals.len()),
                format!("{peer} 3 seeds"),
                Metric::Scaled(pooled, "pooled std"),
                mean,
                pm,
                3.0,
            ));
        }
    }
    Ok(rows)
}

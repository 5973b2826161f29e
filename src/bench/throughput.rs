//! Throughput benchmark (§P1): particle-steps per second on the
//! settle-cylinder scene of `reference/settle_cylinder/` (LIGGGHTS `model
//! hertz tangential history` and its LAMMPS equivalent), with the peers run
//! on the same N, dt, skin and steps in the same session when installed.
//!
//! The initial positions are the peers' own: [`positions`] is
//! `gen_positions.py` (simple-cubic lattice 2.1 mm, 233 columns within
//! 18 mm, layers from z = 1 mm, x/y jitter from Python's Mersenne Twister)
//! reimplemented bit for bit, checked against the stored
//! `positions_N4893_seed1.csv`.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use serde_json::{json, Value};

use super::python_random::PythonRandom;
use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::step::Stepper;
use crate::world::World;

/// The scene file of the peers' settle runs (law, materials, walls, dt, skin).
pub const SCENE_JSON: &str = include_str!("../../reference/settle_cylinder/scene.json");

/// Lattice spacing, fill radius, first layer height, jitter and radius of
/// `gen_positions.py`, m.
const SPACING: f64 = 2.1e-3;
const RFILL: f64 = 18.0e-3;
const Z0: f64 = 1.0e-3;
const JITTER: f64 = 4.0e-5;
const RADIUS: f64 = 1.0e-3;

/// Columns (i, j) of the lattice inside the fill radius, in the order of
/// `gen_positions.py` (233 of them).
pub fn columns() -> Vec<(i32, i32)> {
    let mut c = Vec::new();
    for i in -9..=9 {
        for j in -9..=9 {
            if ((i as f64) * SPACING).hypot((j as f64) * SPACING) <= RFILL + 1e-12 {
                c.push((i, j));
            }
        }
    }
    c
}

/// `gen_positions.py SEED LAYERS`: centres (x, y, z) and radius, m.
pub fn positions(seed: u32, layers: usize) -> Vec<[f64; 4]> {
    let mut rng = PythonRandom::new(seed);
    let cols = columns();
    let mut out = Vec::with_capacity(layers * cols.len());
    for k in 0..layers {
        let z = Z0 + k as f64 * SPACING;
        for &(i, j) in &cols {
            let dx = rng.uniform(-JITTER, JITTER);
            let dy = rng.uniform(-JITTER, JITTER);
            out.push([i as f64 * SPACING + dx, j as f64 * SPACING + dy, z, RADIUS]);
        }
    }
    out
}

/// Layers giving the N closest to `n` (233 particles a layer).
pub fn layers_for(n: usize) -> usize {
    ((n as f64 / columns().len() as f64).round() as usize).max(1)
}

/// The settle scene with these particles, `steps` long, with or without the
/// energy ledger.
pub fn scene(particles: &[[f64; 4]], steps: u64, ledger: bool) -> Result<Scene> {
    scene_with(particles, steps, ledger, |_| {})
}

/// [`scene`] with the scene's JSON edited by `edit` (for the §P3 variants).
pub fn scene_with(particles: &[[f64; 4]], steps: u64, ledger: bool, edit: impl FnOnce(&mut Value)) -> Result<Scene> {
    let mut s: Value = serde_json::from_str(SCENE_JSON).expect("the embedded scene.json is JSON");
    let list: Vec<Value> = particles
        .iter()
        .map(|p| json!({"position": [p[0], p[1], p[2]], "radius": p[3]}))
        .collect();
    s["particles"] =
        json!([{"material": "grain", "source": {"kind": "explicit", "particles": list, "allow_overlap": true}}]);
    s["time"]["duration"] = json!(steps as f64 * 1e-5);
    // The §S overlap limit (default 5% of R) is for scenes whose impacts stay
    // gentle; this soft scene's grains fall up to the column's height onto the
    // floor and the bed. The limit is 1.25 × the Hertz closed-form overlap of
    // a grain hitting the floor at the fastest speed it can reach: free fall
    // from the highest centre, or for the run's duration if that is shorter
    // (N = 20038: 0.18 m, 1.9 m/s, 17% of R, well past 5%; the 200-step
    // scaling runs reach 0.02 m/s whatever their height), so that only more
    // than a physical impact stops the run.
    let top = particles.iter().map(|p| p[2]).fold(0.0f64, f64::max);
    let (e, nu, rho) = grain(&s);
    let radius = particles.first().map_or(1e-3, |p| p[3]);
    let mass = rho * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    let (h_max, _) = crate::timestep::hertz_impact(
        mass,
        radius,
        e / (2.0 * (1.0 - nu * nu)),
        (2.0 * 9.81 * top).sqrt().min(9.81 * steps as f64 * 1e-5).max(1e-3),
    );
    s["limits"]["max_overlap_fraction"] = json!((1.25 * h_max / radius).clamp(0.05, 0.5));
    s["output"]["ledger"] = json!(ledger);
    // Nothing here reads an orientation, and the peers track none (their
    // spheres carry ω only): the update is a §P3 row (`p3/orientation`).
    s["output"]["orientation"] = json!(false);
    edit(&mut s);
    Scene::from_json(&s.to_string(), "settle_cylinder/scene.json")
}

/// The world of [`scene`], built.
pub fn world(particles: &[[f64; 4]], steps: u64, ledger: bool) -> Result<World> {
    Ok(scene(particles, steps, ledger)?.build()?.world)
}

/// One line of `throughput.csv`.
#[derive(Debug, Clone)]
pub struct Row {
    /// `settle_cylinder`, or a §P3 variant (`settle_cylinder/no_friction`, …).
    pub scene: String,
    /// `granudem`, `liggghts`, `lammps`.
    pub code: String,
    pub n: usize,
    pub threads: usize,
    /// `falling` (steps 1–F), `settled` (the S steps after), `scaling` (first steps).
    pub phase: String,
    pub steps: u64,
    pub wall_seconds: f64,
    pub particle_steps_per_s: f64,
    /// Peak resident memory of the process during the run, bytes (0: unknown).
    pub peak_rss: u64,
    /// Touching contacts (pairs and walls) per particle at the end of the phase (NaN for peers).
    pub contacts_per_particle: f64,
    /// Candidate pairs of the neighbour list per particle (half list, skin included).
    pub neighbours_per_particle: f64,
    /// `measured` (this run) or `stored` (reference/settle_cylinder/throughput.csv).
    pub source: String,
    /// granudem rows: our particle-steps/s over LIGGGHTS's / LAMMPS's on the same N and phase.
    pub ratio_liggghts: f64,
    pub ratio_lammps: f64,
    /// Which peer figures the ratios use (`measured`; `bracketed`: measured,
    /// against our runs just before and after the peer, see [`fill_ratios`];
    /// `stored`; or empty).
    pub ratio_source: String,
    /// Free-form: what the row shows.
    pub note: String,
}

impl Row {
    fn new(scene: &str, code: &str, n: usize, threads: usize, phase: &str, steps: u64, wall: f64) -> Row {
        Row {
            scene: scene.into(),
            code: code.into(),
            n,
            threads,
            phase: phase.into(),
            steps,
            wall_seconds: wall,
            particle_steps_per_s: n as f64 * steps as f64 / wall,
            peak_rss: 0,
            contacts_per_particle: f64::NAN,
            neighbours_per_particle: f64::NAN,
            source: "measured".into(),
            ratio_liggghts: f64::NAN,
            ratio_lammps: f64::NAN,
            ratio_source: String::new(),
            note: String::new(),
        }
    }
}

/// `throughput.csv`.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "scene,code,N,threads,phase,steps,wall_s,particle_steps_per_s,peak_rss,contacts_per_particle,neighbours_per_particle,source,ratio_liggghts,ratio_lammps,ratio_source,note\n",
    );
    for r in rows {
        s += &format!(
            "{},{},{},{},{},{},{:.4},{:.4e},{},{:.4},{:.4},{},{:.3},{:.3},{},\"{}\"\n",
            r.scene,
            r.code,
            r.n,
            r.threads,
            r.phase,
            r.steps,
            r.wall_seconds,
            r.particle_steps_per_s,
            r.peak_rss,
            r.contacts_per_particle,
            r.neighbours_per_particle,
            r.source,
            r.ratio_liggghts,
            r.ratio_lammps,
            r.ratio_source,
            r.note.replace('"', "'")
        );
    }
    s
}

/// Peak resident set of this process since the last [`reset_peak_rss`], bytes.
pub fn peak_rss() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<u64>().ok()))
        })
        .map_or(0, |kb| kb * 1024)
}

/// Resets the peak resident set (Linux: `5` into `/proc/self/clear_refs`).
pub fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// A pool of `threads` threads for one benchmark run.
fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Failed(format!("thread pool: {e}")))
}

/// `steps` steps of `world`, timed (wall seconds).
fn timed_steps(stepper: &mut Stepper, world: &mut World, steps: u64) -> Result<f64> {
    let t = Instant::now();
    stepper.steps(world, steps)?;
    Ok(t.elapsed().as_secs_f64())
}

/// granudem on the settle scene: `phases` = [(name, steps)], one after the
/// other from the peers' initial positions. Runs in a pool of `threads`.
/// Returns one row per phase and the final world.
pub fn run_ours(
    scene_name: &str,
    particles: &[[f64; 4]],
    phases: &[(&str, u64)],
    threads: usize,
    ledger: bool,
    edit: impl FnOnce(&mut Value),
) -> Result<(Vec<Row>, World)> {
    let total: u64 = phases.iter().map(|p| p.1).sum();
    let scene = scene_with(particles, total, ledger, edit)?;
    pool(threads)?.install(|| {
        reset_peak_rss();
        let mut world = scene.build()?.world;
        let mut stepper = Stepper::new();
        // Observers read the per-contact records only at the end.
        stepper.forces.path.records = false;
        stepper.prime(&mut world)?;
        let mut rows = Vec::new();
        let n = world.particles.len();
        for &(name, steps) in phases.iter().filter(|p| p.1 > 0) {
            let wall = timed_steps(&mut stepper, &mut world, steps)?;
            let mut r = Row::new(scene_name, "granudem", n, threads, name, steps, wall);
            r.peak_rss = peak_rss();
            r.contacts_per_particle = stepper.forces.counts.total() as f64 / n as f64;
            r.neighbours_per_particle = world.neighbours.pairs.len() as f64 / n as f64;
            rows.push(r);
        }
        Ok((rows, world))
    })
}

/// The grain material's E, ν and ρ in the settle scene `s`.
fn grain(s: &Value) -> (f64, f64, f64) {
    let field = |k: &str| {
        s["materials"]["grain"][k]
            .as_f64()
            .expect("the embedded scene.json gives the grain's E, nu, rho")
    };
    (field("youngs_modulus"), field("poisson_ratio"), field("density"))
}

/// The paper's law on the settle scene `s` (`oquendo_munoz_2008`, eqs.
/// 1–7): γn for a restitution of 0.5 between two of its grains meeting at
/// 0.5 m/s (Müller and Pöschel's approximant, m* = m/2, k = (4/3) E* √(R/2)
/// of the grain material and the particles' radius), μk = μs = 0.5 and
/// tan θr = 0.05 (against `hertz_history`'s e = 0.5, μ = 0.5).
pub fn paper_law_contact(s: &Value, radius: f64) -> Value {
    let (e, nu, rho) = grain(s);
    let mass = rho * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    let stiffness = 4.0 / 3.0 * (e / (2.0 * (1.0 - nu * nu))) * (0.5 * radius).sqrt();
    let gamma_n = crate::closed_form::restitution::gamma_n_for_restitution(0.5, 0.5 * mass, stiffness, 0.5);
    json!({"law": "oquendo_munoz_2008", "gamma_n": gamma_n, "mu_k": 0.5, "mu_s": 0.5, "tan_theta_r": 0.05})
}

/// `granudem run` of the settle scene with the scene's own outputs (its
/// rows, the energy ledger, orientations and interior sampling as the
/// scene file leaves them to their defaults), one thread, through
/// [`crate::run::run_scene`]: what a user's `granudem --threads 1 run`
/// costs, the observations included and the set-up not (as the peers'
/// "Loop time"). With `paper`, the scene's contact law is the paper's
/// ([`paper_law_contact`]; row `settle_cylinder/paper`), else the scene's
/// own (`settle_cylinder/run`). Its ratio to each peer's row of the same
/// phase in `rows` (the peers' `hertz tangential history`) is in its note
/// and ratio columns.
fn run_row(particles: &[[f64; 4]], steps: u64, rows: &[Row], paper: bool) -> Result<Row> {
    let radius = particles.first().map_or(1e-3, |p| p[3]);
    let mut contact = Value::Null;
    let scene = scene_with(particles, steps, true, |s| {
        if let Some(o) = s["output"].as_object_mut() {
            o.remove("ledger");
            o.remove("orientation");
        }
        if paper {
            contact = paper_law_contact(s, radius);
            s["contact"] = contact.clone();
        }
    })?;
    let out = pool(1)?.install(|| crate::run::run_scene(&scene, false, None))?;
    let n = particles.len();
    let mut r = Row::new(
        if paper {
            "settle_cylinder/paper"
        } else {
            "settle_cylinder/run"
        },
        "granudem",
        n,
        1,
        "falling",
        steps,
        out.summary.wall_seconds,
    );
    r.contacts_per_particle = out.stepper.forces.counts.total() as f64 / n as f64;
    r.neighbours_per_particle = out.world.neighbours.pairs.len() as f64 / n as f64;
    let peer = |code: &str| {
        rows.iter()
            .filter(|p| p.code == code && p.n == n && p.phase == "falling" && p.steps == steps)
            .min_by_key(|p| p.source != "measured")
            .map(|p| (r.particle_steps_per_s / p.particle_steps_per_s, p.source.clone()))
    };
    let mut sources = Vec::new();
    for (code, ratio) in [("liggghts", &mut r.ratio_liggghts), ("lammps", &mut r.ratio_lammps)] {
        if let Some((x, src)) = peer(code) {
            *ratio = x;
            sources.push(src);
        }
    }
    sources.dedup();
    r.ratio_source = sources.join("+");
    let ratio = |x: f64, peer: &str| {
        if x.is_nan() {
            format!("no {peer} row of these steps")
        } else {
            format!("x{x:.2} {peer}")
        }
    };
    let law = if paper {
        format!(
            "the paper's law (gamma_n {:.3e}: e = 0.5 at 0.5 m/s; mu_k = mu_s = 0.5, tan_theta_r = 0.05) ",
            contact["gamma_n"].as_f64().unwrap_or(f64::NAN)
        )
    } else {
        String::new()
    };
    r.note = format!(
        "`run` {law}with the scene's outputs ({} rows; ledger {}, orientations {}, interior samples {}): {}, {}",
        scene.output.rows,
        scene.output.ledger,
        scene.output.orientation,
        scene.output.interior_samples,
        ratio(r.ratio_liggghts, "LIGGGHTS"),
        ratio(r.ratio_lammps, "LAMMPS")
    );
    Ok(r)
}

/// A peer code installed on this machine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Peer {
    Liggghts,
    Lammps,
}

impl Peer {
    pub fn name(self) -> &'static str {
        match self {
            Peer::Liggghts => "liggghts",
            Peer::Lammps => "lammps",
        }
    }
    fn binary(self) -> &'static str {
        match self {
            Peer::Liggghts => "liggghts",
            Peer::Lammps => "lmp",
        }
    }
    fn deck(self) -> &'static str {
        match self {
            Peer::Liggghts => include_str!("../../reference/settle_cylinder/liggghts.in"),
            Peer::Lammps => include_str!("../../reference/settle_cylinder/lammps.in"),
        }
    }
    /// Whether the binary is on the PATH.
    pub fn installed(self) -> bool {
        Command::new("sh")
            .arg("-c")
            .arg(format!("command -v {} >/dev/null", self.binary()))
            .status()
            .map(|s| s.success())
            .unwrap_or(false)
    }
}

/// The peers' data file (`gen_positions.py` OUT.data) for these particles.
pub fn data_file(particles: &[[f64; 4]]) -> String {
    let ztop = 0.01 + particles.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
    let mut s = format!(
        "granudem settle_cylinder\n\n{} atoms\n1 atom types\n\n-0.021 0.021 xlo xhi\n-0.021 0.021 ylo yhi\n-0.001 {ztop:.6} zlo zhi\n\nAtoms\n\n",
        particles.len()
    );
    for (k, p) in particles.iter().enumerate() {
        s += &format!("{} 1 {:e} 2500 {:e} {:e} {:e}\n", k + 1, 2.0 * p[3], p[0], p[1], p[2]);
    }
    s
}

/// Runs a peer serially (one process, OMP_NUM_THREADS=1) on the deck of
/// `reference/settle_cylinder` with its run lengths set to `falling` and
/// `settled` (0: that phase is skipped), in `dir`. Rows from the peer's own
/// "Loop time" of each `run` (set-up excluded) and "Ave neighs/atom".
pub fn run_peer(peer: Peer, particles: &[[f64; 4]], falling: u64, settled: u64, dir: &Path) -> Result<Vec<Row>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let data = dir.join("pos.data");
    std::fs::write(&data, data_file(particles)).map_err(|e| Error::io(&data, e))?;
    let deck: String = peer
        .deck()
        .lines()
        .map(|l| match l.trim() {
            "run 40000" => format!("run {falling}"),
            "run 20000" => format!("run {settled}"),
            t if t.starts_with("dump") => String::new(),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let input = dir.join(format!("{}.in", peer.name()));
    std::fs::write(&input, deck).map_err(|e| Error::io(&input, e))?;
    let log = dir.join(format!("log_{}.txt", peer.name()));
    let mut cmd = Command::new("/usr/bin/time");
    cmd.current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .arg("-f")
        .arg("granudem-max-rss-kb %M")
        .arg(peer.binary());
    if peer == Peer::Liggghts {
        cmd.args(["-echo", "none"]);
    }
    cmd.args([
        "-log",
        log.to_str().unwrap_or("log.txt"),
        "-var",
        "DATA",
        "pos.data",
        "-var",
        "TAG",
        "bench",
    ])
    .args(["-in", input.to_str().unwrap_or("peer.in")]);
    let out = cmd
        .output()
        .map_err(|e| Error::Failed(format!("{}: {e}", peer.binary())))?;
    let text = std::fs::read_to_string(&log).map_err(|e| Error::io(&log, e))?;
    if !out.status.success() {
        return Err(Error::Failed(format!(
            "{} failed ({}); see {}",
            peer.binary(),
            out.status,
            log.display()
        )));
    }
    let rss_kb: u64 = String::from_utf8_lossy(&out.stderr)
        .lines()
        .find_map(|l| {
            l.strip_prefix("granudem-max-rss-kb ")
                .and_then(|v| v.trim().parse().ok())
        })
        .unwrap_or(0);
    let loops: Vec<f64> = text
        .lines()
        .filter_map(|l| l.strip_prefix("Loop time of "))
        .filter_map(|l| l.split_whitespace().next().and_then(|v| v.parse().ok()))
        .collect();
    let neighs: Vec<f64> = text
        .lines()
        .filter_map(|l| l.strip_prefix("Ave neighs/atom = "))
        .filter_map(|v| v.trim().parse().ok())
        .collect();
    let n = particles.len();
    let mut rows = Vec::new();
    for (k, (phase, steps)) in [("falling", falling), ("settled", settled)].into_iter().enumerate() {
        if steps == 0 {
            continue;
        }
        let wall = *loops.get(k).ok_or_else(|| {
            Error::Failed(format!(
                "{}: no loop time for run {} in {}",
                peer.name(),
                k + 1,
                log.display()
            ))
        })?;
        let mut r = Row::new("settle_cylinder", peer.name(), n, 1, phase, steps, wall);
        r.peak_rss = rss_kb * 1024;
        r.neighbours_per_particle = neighs.get(k).copied().unwrap_or(f64::NAN);
        rows.push(r);
    }
    Ok(rows)
}

/// The stored peer figures (`reference/settle_cylinder/throughput.csv`):
/// for each (peer, N, phase) the best (largest) particle-steps/s of its runs.
pub fn stored_peers() -> Vec<Row> {
    let text = include_str!("../../reference/settle_cylinder/throughput.csv");
    let mut best: Vec<Row> = Vec::new();
    for l in text.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        if f.len() < 8 {
            continue;
        }
        // peer,version,N,phase,steps,wall_s,particle_steps_per_s,neighbours_per_particle,...
        let (peer, n, phase) = (f[0], f[2].parse().unwrap_or(0usize), f[3]);
        let (steps, wall) = (f[4].parse().unwrap_or(0u64), f[5].parse().unwrap_or(f64::NAN));
        let mut r = Row::new("settle_cylinder", peer, n, 1, phase, steps, wall);
        r.neighbours_per_particle = f[7].parse().unwrap_or(f64::NAN);
        r.source = "stored".into();
        r.note = "best of the stored runs (reference/settle_cylinder/throughput.csv)".into();
        match best
            .iter_mut()
            .find(|b| b.code == r.code && b.n == r.n && b.phase == r.phase)
        {
            Some(b) if b.particle_steps_per_s < r.particle_steps_per_s => *b = r,
            Some(_) => {}
            None => best.push(r),
        }
    }
    best
}

/// Scene name of the alternated runs of [`paired_threads`].
pub const PAIRED: &str = "settle_cylinder/paired";

/// Rounds of [`paired_threads`] and steps of each of its runs.
const PAIRED_ROUNDS: usize = 6;
const PAIRED_STEPS: u64 = 2000;

/// The two-thread speed-up on the settled phase, measured so that the
/// machine's drift cancels: one thread's and two threads' full runs are
/// minutes apart, and this machine's speed can change twofold within
/// minutes (other tenants share its cores). From one settled state
/// (`world`), `rounds` rounds of three runs of `steps` steps each, in an
/// order that rotates from round to round: one thread, two threads, and two
/// one-thread runs at once (each on its own thread with a pool of one: what
/// the machine gives two independent runs at that moment, the ceiling of
/// any two-thread figure). Each round gives the speed-up t₁/t₂ and the
/// ceiling 2 t₁/(the slower of the two at once); both are quoted as median
/// and range over the rounds. Every run must end in the one-thread run's
/// state, bit for bit.
///
/// Returns the rows: per kind of run its median wall time over the rounds
/// (the two at once as their summed throughput), notes giving the figures.
pub fn paired_threads(world: &World, rounds: usize, steps: u64) -> Result<Vec<Row>> {
    let n = world.particles.len();
    let run = |threads: usize| -> Result<(f64, u64)> {
        pool(threads)?.install(|| {
            let mut w = world.clone();
            let mut stepper = Stepper::new();
            stepper.forces.path.records = false;
            stepper.prime(&mut w)?;
            let wall = timed_steps(&mut stepper, &mut w, steps)?;
            Ok((wall, fingerprint(&w)))
        })
    };
    let both = || {
        std::thread::scope(|scope| {
            let a = scope.spawn(|| run(1));
            let b = run(1)?;
            let a = a
                .join()
                .map_err(|_| Error::Failed("a run of paired_threads panicked".into()))??;
            Ok::<_, Error>((a.0.max(b.0), [a.1, b.1]))
        })
    };
    let (mut one, mut two, mut at_once) = (Vec::new(), Vec::new(), Vec::new());
    let mut prints = Vec::new();
    for round in 0..rounds {
        for k in 0..3 {
            match (round + k) % 3 {
                0 => {
                    let (s, p) = run(1)?;
                    one.push(s);
                    prints.push(p);
                }
                1 => {
                    let (s, p) = run(2)?;
                    two.push(s);
                    prints.push(p);
                }
                _ => {
                    let (s, p) = both()?;
                    at_once.push(s);
                    prints.extend(p);
                }
            }
        }
    }
    if prints.iter().any(|p| *p != prints[0]) {
        return Err(Error::Failed(format!(
            "paired_threads: the runs from one state at N = {n} did not all end in the same state (fingerprints {prints:x?})"
        )));
    }
    let speedup: Vec<f64> = one.iter().zip(&two).map(|(a, b)| a / b).collect();
    let ceiling: Vec<f64> = one.iter().zip(&at_once).map(|(a, b)| 2.0 * a / b).collect();
    let spread = |v: &[f64]| {
        let (lo, hi) = (
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(0.0, f64::max),
        );
        format!("x{:.2} (x{lo:.2}..x{hi:.2})", median(v))
    };
    let summary = format!(
        "{rounds} rounds from one settled state: two threads {} of one thread; two one-thread runs at once {} of one alone; all runs bit-identical",
        spread(&speedup),
        spread(&ceiling)
    );
    let mut rows = Vec::new();
    for (threads, walls, what) in [
        (1, &one, "one thread"),
        (2, &two, "two threads"),
        (2, &at_once, "two one-thread runs at once, the slower"),
    ] {
        let mut r = Row::new(PAIRED, "granudem", n, threads, "settled", steps, median(walls));
        if what.starts_with("two one-thread") {
            r.particle_steps_per_s *= 2.0;
        }
        r.peak_rss = peak_rss();
        r.note = format!("{what}, median wall of {rounds}: {summary}");
        rows.push(r);
    }
    Ok(rows)
}

/// The median of a non-empty list.
fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

/// Scene name of granudem's runs again after each peer (see [`fill_ratios`]).
pub const BRACKET: &str = "settle_cylinder/bracket";

/// Fills each granudem settle row's ratios from the peer rows of the same N,
/// phase and steps (measured in this run when there are any, else stored).
///
/// The machine's speed can change by a factor of two within minutes (other
/// tenants share its cores), and the peers run for minutes after ours. So
/// `measure` runs granudem again, one thread, right after each peer
/// ([`BRACKET`] rows): a one-thread row's ratio to a measured peer is then
/// the geometric mean of granudem's figures just before and just after
/// that peer over the peer's figure (`ratio_source` `bracketed`),
/// and its note gives both figures and how far they differ.
pub fn fill_ratios(rows: &mut [Row]) {
    let same = |a: &Row, b: &Row| a.n == b.n && a.phase == b.phase && a.steps == b.steps;
    let ours = |r: &Row| r.code == "granudem" && r.threads == 1 && (r.scene == "settle_cylinder" || r.scene == BRACKET);
    let mut filled = Vec::new();
    for (k, r) in rows.iter().enumerate() {
        if r.code != "granudem" || r.scene != "settle_cylinder" {
            continue;
        }
        let mut ratios = [f64::NAN; 2];
        let mut sources = Vec::new();
        let mut notes = Vec::new();
        for (q, peer) in ["liggghts", "lammps"].into_iter().enumerate() {
            let find = |src: &str| {
                rows.iter()
                    .position(|p| p.code == peer && same(p, r) && p.source == src)
            };
            let Some(at) = find("measured").or_else(|| find("stored")) else {
                continue;
            };
            let p = &rows[at];
            let before = rows[..at].iter().rposition(|g| ours(g) && same(g, r));
            let after = rows[at..].iter().position(|g| ours(g) && same(g, r)).map(|d| at + d);
            match (r.threads, p.source.as_str(), before, after) {
                (1, "measured", Some(b), Some(a)) => {
                    let (fb, fa) = (rows[b].particle_steps_per_s, rows[a].particle_steps_per_s);
                    ratios[q] = (fb * fa).sqrt() / p.particle_steps_per_s;
                    sources.push("bracketed".to_string());
                    notes.push(format!(
                        "x {}: granudem {fb:.3e} before, {fa:.3e} after ({:+.0} %)",
                        p.code,
                        100.0 * (fa / fb - 1.0)
                    ));
                }
                _ => {
                    ratios[q] = r.particle_steps_per_s / p.particle_steps_per_s;
                    sources.push(p.source.clone());
                }
            }
        }
        sources.dedup();
        filled.push((k, ratios, sources.join("+"), notes.join("; ")));
    }
    for (k, [l, m], source, note) in filled {
        let r = &mut rows[k];
        (r.ratio_liggghts, r.ratio_lammps, r.ratio_source) = (l, m, source);
        if !note.is_empty() {
            r.note = note;
        }
    }
}

/// Short table for the terminal.
pub fn table(rows: &[Row]) -> String {
    let mut s = format!(
        "{:<34} {:>9} {:>7} {:>3} {:>8} {:>6} {:>11} {:>8} {:>6} {:>9} {:>8}\n",
        "scene", "code", "N", "thr", "phase", "steps", "p-steps/s", "RSS MB", "Z", "x LIGGGHTS", "x LAMMPS"
    );
    for r in rows {
        s += &format!(
            "{:<34} {:>9} {:>7} {:>3} {:>8} {:>6} {:>11.3e} {:>8.1} {:>6.2} {:>9.2} {:>8.2}{}\n",
            r.scene,
            if r.source == "stored" {
                format!("{}*", r.code)
            } else {
                r.code.clone()
            },
            r.n,
            r.threads,
            r.phase,
            r.steps,
            r.particle_steps_per_s,
            r.peak_rss as f64 / 1e6,
            r.contacts_per_particle,
            r.ratio_liggghts,
            r.ratio_lammps,
            if r.note.is_empty() {
                String::new()
            } else {
                format!("  {}", r.note)
            }
        );
    }
    s
}

/// Fitted exponent b of wall time ∝ N^b over the `scaling` rows (least squares in log–log).
pub fn scaling_exponent(rows: &[Row]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.phase == "scaling" && r.code == "granudem")
        .map(|r| ((r.n as f64).ln(), (r.wall_seconds / r.steps as f64).ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / m, sy / m);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - mx) * (p.1 - my), a.1 + (p.0 - mx).powi(2))
    });
    Some(sxy / sxx)
}

/// Bit-exact fingerprint of a world's positions and velocities.
pub fn fingerprint(w: &World) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in w.particles.position.iter().chain(&w.particles.velocity) {
        for x in v.iter() {
            h = (h ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The whole benchmark. `quick`: N = 4893 only, first 2000 steps (peers run
/// the same 2000 steps when installed: a few seconds), a short §P3 table,
/// scaling up to 1e5. Full: N = 4893 and 20038, 40000 falling + 20000 settled
/// steps, 1 and 2 threads at N = 20038 (with a bit-identity check), peers on
/// the same N and steps, §P3 table, scaling 1e3–1e6.
///
/// `save` receives the rows measured so far (ratios filled) after each
/// block, so that a late failure loses nothing already measured.
pub fn measure(quick: bool, work: &Path, log: impl Fn(&str), save: impl Fn(&[Row]) -> Result<()>) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let partial = |rows: &[Row]| {
        let mut r = rows.to_vec();
        fill_ratios(&mut r);
        save(&r)
    };
    let peers: Vec<Peer> = [Peer::Liggghts, Peer::Lammps]
        .into_iter()
        .filter(|p| p.installed())
        .collect();
    for p in [Peer::Liggghts, Peer::Lammps] {
        if !peers.contains(&p) {
            log(&format!(
                "{} is not installed: its ratios use the stored figures of reference/settle_cylinder/throughput.csv (labelled `stored`)",
                p.binary()
            ));
        }
    }
    let (falling, settled) = if quick { (2000, 0) } else { (40000, 20000) };
    let sizes: &[(usize, &[usize])] = if quick {
        &[(21, &[1])]
    } else {
        &[(21, &[1]), (86, &[1, 2])]
    };
    for &(layers, threads) in sizes {
        let particles = positions(1, layers);
        let n = particles.len();
        let mut phases = vec![("falling", falling)];
        if settled > 0 {
            phases.push(("settled", settled));
        }
        let mut prints = Vec::new();
        let mut settled_world = None;
        for &t in threads {
            log(&format!("granudem N = {n}, {t} thread(s), {falling} + {settled} steps"));
            let (r, w) = run_ours("settle_cylinder", &particles, &phases, t, false, |_| {})?;
            prints.push((t, fingerprint(&w)));
            settled_world.get_or_insert(w);
            rows.extend(r);
            partial(&rows)?;
        }
        if let (true, Some(w)) = (prints.len() > 1, &settled_world) {
            let same = prints.iter().all(|p| p.1 == prints[0].1);
            log(&format!(
                "granudem N = {n}: one and two threads and two one-thread runs at once, in turn, {PAIRED_ROUNDS} rounds of {PAIRED_STEPS} settled steps"
            ));
            let paired = paired_threads(w, PAIRED_ROUNDS, PAIRED_STEPS)?;
            for r in rows
                .iter_mut()
                .filter(|r| r.code == "granudem" && r.n == n && r.threads > 1)
            {
                r.note = format!(
                    "{} to 1 thread after {} steps; the speed-up without the drift between runs minutes apart: {PAIRED} rows",
                    if same { "bit-identical" } else { "DIFFERENT" },
                    falling + settled
                );
            }
            log(&paired[0].note);
            rows.extend(paired);
            partial(&rows)?;
        }
        for &p in &peers {
            log(&format!("{} N = {n}, {falling} + {settled} steps", p.name()));
            match run_peer(
                p,
                &particles,
                falling,
                settled,
                &work.join(format!("{}_N{n}", p.name())),
            ) {
                Ok(r) => {
                    rows.extend(r);
                    // granudem again, right after the peer (`fill_ratios`).
                    log(&format!("granudem N = {n}, 1 thread, again after {}", p.name()));
                    let (mut again, _) = run_ours(BRACKET, &particles, &phases, 1, false, |_| {})?;
                    for g in &mut again {
                        g.note = format!("granudem again, after {}", p.name());
                        let before = rows.iter().rev().find(|r| {
                            (r.scene == "settle_cylinder" || r.scene == BRACKET)
                                && r.code == "granudem"
                                && r.threads == 1
                                && r.n == n
                                && r.phase == g.phase
                        });
                        if let Some(f) = before {
                            let drift = g.particle_steps_per_s / f.particle_steps_per_s - 1.0;
                            if drift.abs() > 0.1 {
                                log(&format!(
                                    "the machine's speed changed while {} ran: granudem's {} phase ran {:+.0} % against its run just before; the bracketed ratio is uncertain by about that much",
                                    p.name(),
                                    g.phase,
                                    100.0 * drift
                                ));
                            }
                        }
                    }
                    rows.extend(again);
                }
                Err(e) => log(&format!("{} failed: {e}", p.name())),
            }
            partial(&rows)?;
        }
    }
    if peers.len() < 2 || quick {
        let stored: Vec<Row> = stored_peers()
            .into_iter()
            .filter(|s| {
                !rows
                    .iter()
                    .any(|r| r.code == s.code && r.n == s.n && r.phase == s.phase && r.steps == s.steps)
            })
            .collect();
        rows.extend(stored);
    }
    fill_ratios(&mut rows);
    partial(&rows)?;
    for (paper, law) in [(false, ""), (true, ", the paper's law")] {
        log(&format!(
            "granudem run, N = 4893, 1 thread, {falling} steps, the scene's default outputs{law}"
        ));
        let run = run_row(&positions(1, 21), falling, &rows, paper)?;
        log(&run.note);
        rows.push(run);
        partial(&rows)?;
    }
    rows.extend(p3_rows(quick, &log)?);
    partial(&rows)?;
    // Scaling in N: the first steps of taller lattices (O(N) neighbour
    // search, contacts, integration).
    let layers: &[usize] = if quick { &[4, 43, 429] } else { &[4, 43, 429, 4292] };
    for &l in layers {
        let particles = positions(1, l);
        let steps = if quick { 100 } else { 200 };
        log(&format!("scaling N = {}, {steps} steps", particles.len()));
        let (mut r, _) = run_ours(
            "settle_cylinder/tall",
            &particles,
            &[("scaling", steps)],
            1,
            false,
            |_| {},
        )?;
        rows.append(&mut r);
        partial(&rows)?;
    }
    Ok(rows)
}

/// §P3: what each term costs, as ratios to the peer-compatible scene on the
/// same particles and steps (first steps of the fall, 1 thread).
fn p3_rows(quick: bool, log: &impl Fn(&str)) -> Result<Vec<Row>> {
    let particles = positions(1, 21);
    let steps = if quick { 1000 } else { 4000 };
    let ph = [("falling", steps)];
    let mut out = Vec::new();
    log(&format!("§P3 variants, N = {}, {steps} steps each", particles.len()));
    let (base, _) = run_ours("settle_cylinder", &particles, &ph, 1, false, |_| {})?;
    let base = base[0].clone();
    let variants: [(&str, bool, &str, Box<dyn Fn(&mut Value)>); 5] = [
        (
            "p3/reference_stage",
            false,
            "same scene, reference force stage (fused stage off): the fused stage's gain is the inverse",
            Box::new(|_| {}),
        ),
        (
            "p3/ledger_on",
            true,
            "energy ledger kept (the fused stage's lanes hand on each contact's damping and spring forces; their work rates summed once an evaluation)",
            Box::new(|_| {}),
        ),
        (
            "p3/rolling_cdt",
            false,
            "with rolling resistance mu_r = 0.1 (cdt torque in the fused stage's lanes)",
            Box::new(|s| s["contact"]["mu_r"] = json!(0.1)),
        ),
        (
            "p3/orientation",
            false,
            "orientations tracked (quaternion leap-frog each step, as `run` does for particles.csv)",
            Box::new(|s| s["output"]["orientation"] = json!(true)),
        ),
        (
            "p3/frictionless",
            false,
            "mu = 0: no tangential terms, no history, no torque, no rotation",
            Box::new(|s| s["contact"]["mu"] = json!(0.0)),
        ),
    ];
    let mut base_row = base.clone();
    base_row.scene = "p3/base".into();
    base_row.note = "settle scene as benchmarked (hertz_history, no rolling, no ledger, no orientations)".into();
    out.push(base_row);
    for (name, ledger, note, edit) in variants {
        let (r, _) = if name == "p3/reference_stage" {
            run_reference_stage(&particles, steps)?
        } else {
            run_ours(name, &particles, &ph, 1, ledger, |s| edit(s))?
        };
        let mut r = r[0].clone();
        r.scene = name.into();
        r.note = format!(
            "{note}; cost x{:.2} of base",
            base.particle_steps_per_s / r.particle_steps_per_s
        );
        out.push(r);
    }
    // A lone particle: no neighbour search at all.
    let lone = [[0.0, 0.0, 0.01, 1e-3]];
    let lone_steps = if quick { 20000 } else { 200000 };
    let (r, w) = run_ours("p3/lone_particle", &lone, &[("falling", lone_steps)], 1, false, |_| {})?;
    let mut r = r[0].clone();
    r.note = format!(
        "{} neighbour builds; {:.0} ns a step vs {:.0} ns a particle-step in base",
        w.neighbours.builds,
        1e9 / r.particle_steps_per_s,
        1e9 / base.particle_steps_per_s
    );
    out.push(r);
    Ok(out)
}

/// The settle scene with the fused stage switched off (reference stage).
fn run_reference_stage(particles: &[[f64; 4]], steps: u64) -> Result<(Vec<Row>, World)> {
    let scene = scene(particles, steps, false)?;
    pool(1)?.install(|| {
        reset_peak_rss();
        let mut world = scene.build()?.world;
        let mut stepper = Stepper::new();
        stepper.forces.path.fast = false;
        stepper.prime(&mut world)?;
        let wall = timed_steps(&mut stepper, &mut world, steps)?;
        let n = world.particles.len();
        let mut r = Row::new("p3/reference_stage", "granudem", n, 1, "falling", steps, wall);
        r.peak_rss = peak_rss();
        r.contacts_per_particle = stepper.forces.counts.total() as f64 / n as f64;
        r.neighbours_per_particle = world.neighbours.pairs.len() as f64 / n as f64;
        Ok((vec![r], world))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The alternated runs start from one state and end in one (the two-
    /// thread pass runs from N = 2048), and the rows carry their medians:
    /// the speed-up quoted is that of the walls in the rows.
    #[test]
    fn paired_runs_end_alike_and_quote_their_medians() {
        let particles = positions(1, 10);
        assert!(particles.len() > 2048, "N = {}", particles.len());
        let mut w = world(&particles, 40, false).unwrap();
        let mut stepper = Stepper::new();
        for _ in 0..20 {
            stepper.step(&mut w).unwrap();
        }
        let rows = paired_threads(&w, 3, 20).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows.iter().map(|r| r.threads).collect::<Vec<_>>(), [1, 2, 2]);
        assert!(rows
            .iter()
            .all(|r| r.scene == PAIRED && r.steps == 20 && r.wall_seconds > 0.0));
        let note = &rows[0].note;
        assert!(note.contains("3 rounds") && note.contains("bit-identical"), "{note}");
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn positions_are_the_peers_bit_for_bit() {
        assert_eq!(columns().len(), 233);
        let ours = positions(1, 21);
        let path = crate::reference::reference_dir().join("settle_cylinder/positions_N4893_seed1.csv");
        let text = std::fs::read_to_string(path).unwrap();
        let stored: Vec<[f64; 4]> = text
            .lines()
            .skip(1)
            .filter(|l| !l.is_empty())
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
                [v[0], v[1], v[2], v[3]]
            })
            .collect();
        assert_eq!(ours.len(), 4893);
        assert_eq!(ours, stored);
        assert_eq!(layers_for(20000), 86);
    }

    /// A one-thread row's ratio to a measured peer is the geometric mean of
    /// granudem's runs just before and just after that peer over the
    /// peer's; two threads and stored peers take the row's own figure.
    #[test]
    fn ratios_are_bracketed_by_the_runs_around_each_peer() {
        let row = |scene: &str, code: &str, threads: usize, seconds: f64| {
            Row::new(scene, code, 1000, threads, "settled", 1000, seconds)
        };
        // 1e6 particle-steps over `seconds`.
        let mut rows = vec![
            row("settle_cylinder", "granudem", 1, 0.1),
            row("settle_cylinder", "granudem", 2, 0.05),
            row("settle_cylinder", "liggghts", 1, 0.4),
            row(BRACKET, "granudem", 1, 0.4),
            row("settle_cylinder", "lammps", 1, 1.0),
            row(BRACKET, "granudem", 1, 0.25),
        ];
        fill_ratios(&mut rows);
        let r = &rows[0];
        // LIGGGHTS: √(1e7 · 2.5e6) / 2.5e6 = 2; LAMMPS: √(2.5e6 · 4e6) / 1e6.
        assert!((r.ratio_liggghts - 2.0).abs() < 1e-12, "{}", r.ratio_liggghts);
        assert!((r.ratio_lammps - 10f64.sqrt()).abs() < 1e-12, "{}", r.ratio_lammps);
        assert_eq!(r.ratio_source, "bracketed");
        assert!(r.note.contains("(-75 %)") && r.note.contains("(+60 %)"), "{}", r.note);
        // Every line of the CSV has the header's fields (notes are quoted).
        let text = csv(&rows);
        let fields = |l: &str| {
            l.split('"')
                .step_by(2)
                .map(|part| part.matches(',').count())
                .sum::<usize>()
        };
        let header = fields(text.lines().next().unwrap());
        assert!(text.lines().all(|l| fields(l) == header), "{text}");
        let two = &rows[1];
        assert!((two.ratio_liggghts - 8.0).abs() < 1e-12 && (two.ratio_lammps - 20.0).abs() < 1e-12);
        assert_eq!(two.ratio_source, "measured");
        // Without the run after a peer (a partial save), the row's own figure.
        let mut partial = rows[..3].to_vec();
        fill_ratios(&mut partial);
        assert!((partial[0].ratio_liggghts - 4.0).abs() < 1e-12);
        assert_eq!(partial[0].ratio_source, "measured");
        // Stored peers are not bracketed.
        let mut stored = vec![
            row("settle_cylinder", "granudem", 1, 0.1),
            row("settle_cylinder", "lammps", 1, 0.5),
        ];
        stored[1].source = "stored".into();
        stored.push(row(BRACKET, "granudem", 1, 0.2));
        fill_ratios(&mut stored);
        assert!((stored[0].ratio_lammps - 5.0).abs() < 1e-12);
        assert_eq!(stored[0].ratio_source, "stored");
    }
}

// The paper's law at N = 600, as `granudem calibrate` runs it: the base
// scene of experiments/calibration_default.json with its pour's random
// insertion but no settling criterion, stepped through two phases (falling,
// then the packing forming and at rest), one thread.
// Wall time and this thread's CPU time (the machine may be shared).
// args: falling packed [ledger] [checks]: with `ledger`, the energy ledger is
// kept; with `checks`, the per-contact records are written at every 10th
// step only, where the compression's servo reads them.
use granudem::bench::throughput;
use granudem::scene::Scene;
use granudem::step::Stepper;
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let falling: u64 = a.get(1).map_or(20000, |s| s.parse().unwrap());
    let packed: u64 = a.get(2).map_or(20000, |s| s.parse().unwrap());
    let experiment: serde_json::Value =
        serde_json::from_str(include_str!("../experiments/calibration_default.json")).unwrap();
    let mut base = experiment["base"].clone();
    let source = &mut base["particles"][0]["source"];
    source["kind"] = "random".into();
    source.as_object_mut().unwrap().remove("max_time");
    let scene = Scene::from_json(&base.to_string(), "calibration_default.json#base").unwrap();
    let mut world = scene.build().unwrap().world;
    world.ledger_enabled = a.iter().skip(3).any(|s| s == "ledger");
    let checks = a.iter().skip(3).any(|s| s == "checks");
    let mut stepper = Stepper::new();
    stepper.prime(&mut world).unwrap();
    let n = world.particles.len();
    println!(
        "N = {n}, dt = {:.3e} s, ledger {}, records {}, law {:?}",
        world.dt,
        world.ledger_enabled,
        if checks { "every 10th step" } else { "every step" },
        world.law
    );
    for (name, steps) in [("falling", falling), ("packed", packed)] {
        let (t, c) = (Instant::now(), cpu_seconds());
        for k in 1..=steps {
            stepper.forces.path.records = !checks || k % 10 == 0;
            stepper.step(&mut world).unwrap();
        }
        let (s, c) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
        println!(
            "{name:8} {steps:7} steps {s:8.3} s wall {:10.4e} particle-steps/s, {c:8.3} s cpu {:10.4e}  contacts {} (static {}, rolling {}, sliding {}, wall {}) builds {}",
            (n as u64 * steps) as f64 / s,
            (n as u64 * steps) as f64 / c,
            stepper.forces.counts.total(),
            stepper.forces.counts.static_,
            stepper.forces.counts.rolling,
            stepper.forces.counts.sliding,
            stepper.forces.counts.wall,
            world.neighbours.builds
        );
    }
    println!("fingerprint {:016x}", throughput::fingerprint(&world));
}

/// CPU time of this thread so far, s (Linux: /proc/thread-self/schedstat).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    s.split_whitespace()
        .next()
        .and_then(|x| x.parse::<f64>().ok())
        .unwrap_or(f64::NAN)
        * 1e-9
}

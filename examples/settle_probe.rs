// Probe: time the settle scene. args: layers steps ledger(0/1) fused(0/1) full(0/1) [from.csv] [save.csv after steps] [stage: time the force stage alone, `steps` evaluations of the same state]
use granudem::bench::throughput;
use granudem::step::Stepper;
use std::io::Write;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let arg = |k: usize, d: &str| a.get(k).cloned().unwrap_or(d.to_string());
    let layers: usize = arg(1, "21").parse().unwrap();
    let steps: u64 = arg(2, "2000").parse().unwrap();
    let ledger = arg(3, "0") == "1";
    let fused = arg(4, "1") == "1";
    let full = arg(5, "0") == "1";
    let from = arg(6, "-");
    let save = arg(7, "-");
    let stage_only = arg(8, "-") == "stage";
    let mut p = throughput::positions(1, layers);
    let mut vel: Vec<[f64; 6]> = vec![];
    if from != "-" {
        p.clear();
        for l in std::fs::read_to_string(&from).unwrap().lines() {
            let v: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
            p.push([v[0], v[1], v[2], v[3]]);
            vel.push([v[4], v[5], v[6], v[7], v[8], v[9]]);
        }
    }
    let mut w = throughput::world(&p, steps, ledger).unwrap();
    if from != "-" {
        // A saved bed carries its static overlaps (up to ≈ 6% of R at the
        // bottom of N = 20038), beyond the bound from the fall's speed.
        w.max_overlap_fraction = w.max_overlap_fraction.max(0.25);
    }
    for (i, v) in vel.iter().enumerate() {
        w.particles.velocity[i] = nalgebra::Vector3::new(v[0], v[1], v[2]);
        w.particles.angular_velocity[i] = nalgebra::Vector3::new(v[3], v[4], v[5]);
    }
    let mut st = Stepper::new();
    st.forces.path.fast = fused;
    st.forces.path.records = full;
    st.prime(&mut w).unwrap();
    // Stepped on a pool thread, as `bench` does (the caller takes part in
    // each join instead of waiting for two workers).
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let t = std::time::Instant::now();
    pool.install(|| {
        if stage_only {
            for _ in 0..steps {
                let dt = w.dt;
                st.forces.evaluate(&mut w, dt).unwrap();
            }
        } else {
            st.steps(&mut w, steps).unwrap();
        }
    });
    let s = t.elapsed().as_secs_f64();
    println!("N={} steps={} ledger={} fused={} full={} threads={} wall={:.3}s  {:.3e} particle-steps/s  builds={} pairs={} contacts={} wall_contacts={} sliding={}", p.len(), steps, ledger, fused, full, rayon::current_num_threads(), s, p.len() as f64*steps as f64/s, w.neighbours.builds, w.neighbours.pairs.len(), st.forces.counts.total(), st.forces.counts.wall, st.forces.counts.sliding);
    if save != "-" {
        let mut f = std::fs::File::create(&save).unwrap();
        let q = &w.particles;
        for i in 0..q.len() {
            writeln!(
                f,
                "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                q.position[i].x,
                q.position[i].y,
                q.position[i].z,
                q.radius[i],
                q.velocity[i].x,
                q.velocity[i].y,
                q.velocity[i].z,
                q.angular_velocity[i].x,
                q.angular_velocity[i].y,
                q.angular_velocity[i].z
            )
            .unwrap();
        }
    }
}

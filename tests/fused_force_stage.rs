//! The fused `hertz_history` force stage (`src/fused.rs`) against the
//! reference stage (`src/forces.rs`): same forces, torques, contact states,
//! histories, energies and trajectories, bit for bit, on the settle-cylinder
//! scene (the peers' positions, N = 4893) for 1 and 2 threads, with and
//! without the full per-contact records.

use granudem::bench::throughput;
use granudem::step::Stepper;
use granudem::world::World;

/// Runs `steps` steps; `fused` picks the stage, `full` the per-contact records.
fn run(layers: usize, steps: u64, fused: bool, full: bool, threads: usize) -> (World, Stepper, usize) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let p = throughput::positions(1, layers);
        let mut w = throughput::world(&p, steps, false).unwrap();
        let mut st = Stepper::new();
        st.forces.fused.enabled = fused;
        st.forces.fused.full_results = full;
        st.prime(&mut w).unwrap();
        let mut most = 0;
        for _ in 0..steps {
            st.step(&mut w).unwrap();
            most = most.max(st.forces.counts.total());
        }
        (w, st, most)
    })
}

fn bits(v: &[nalgebra::Vector3<f64>]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}

fn assert_same(a: &(World, Stepper, usize), b: &(World, Stepper, usize), what: &str) {
    let (wa, sa, _) = a;
    let (wb, sb, _) = b;
    assert_eq!(
        bits(&wa.particles.position),
        bits(&wb.particles.position),
        "{what}: positions"
    );
    assert_eq!(
        bits(&wa.particles.velocity),
        bits(&wb.particles.velocity),
        "{what}: velocities"
    );
    assert_eq!(
        bits(&wa.particles.angular_velocity),
        bits(&wb.particles.angular_velocity),
        "{what}: spins"
    );
    assert_eq!(bits(&wa.particles.force), bits(&wb.particles.force), "{what}: forces");
    assert_eq!(
        bits(&wa.particles.torque),
        bits(&wb.particles.torque),
        "{what}: torques"
    );
    assert_eq!(wa.pair_state, wb.pair_state, "{what}: pair states");
    assert_eq!(wa.wall_state, wb.wall_state, "{what}: wall states");
    let h = |w: &World| bits(&w.pair_history.iter().map(|h| h[0]).collect::<Vec<_>>());
    assert_eq!(h(wa), h(wb), "{what}: pair histories");
    let hw = |w: &World| bits(&w.wall_history.iter().map(|h| h[0]).collect::<Vec<_>>());
    assert_eq!(hw(wa), hw(wb), "{what}: wall histories");
    assert_eq!(
        sa.forces.elastic_energy.to_bits(),
        sb.forces.elastic_energy.to_bits(),
        "{what}: energy"
    );
    assert_eq!(sa.forces.counts, sb.forces.counts, "{what}: counts");
    assert_eq!(
        sa.forces.max_overlap.0.to_bits(),
        sb.forces.max_overlap.0.to_bits(),
        "{what}: overlap"
    );
    for (x, y) in wa.walls.iter().zip(&wb.walls) {
        assert_eq!(bits(&[x.force]), bits(&[y.force]), "{what}: wall force");
        assert_eq!(x.normal_load.to_bits(), y.normal_load.to_bits(), "{what}: wall load");
    }
}

#[test]
fn fused_stage_is_bit_identical_to_the_reference_stage() {
    // 1500 steps: the bottom layers hit the floor and each other (thousands
    // of contacts, sticking and sliding, several neighbour rebuilds).
    let steps = 1500;
    let reference = run(21, steps, false, true, 1);
    assert!(reference.2 > 1000, "at most {} contacts", reference.2);
    assert!(
        reference.1.forces.counts.static_ > 0 && reference.1.forces.counts.sliding > 0,
        "{:?}",
        reference.1.forces.counts
    );
    assert!(reference.0.neighbours.builds > 1);
    let fused = run(21, steps, true, true, 1);
    assert_same(&reference, &fused, "fused, 1 thread");
    // Per-contact records too.
    for (k, (a, b)) in reference.1.forces.pair.iter().zip(&fused.1.forces.pair).enumerate() {
        assert_eq!(a.touching(), b.touching(), "pair {k}");
        if a.touching() {
            assert_eq!(
                bits(&[a.force(), a.normal, a.history]),
                bits(&[b.force(), b.normal, b.history]),
                "pair {k}"
            );
            assert_eq!(a.energy.to_bits(), b.energy.to_bits(), "pair {k}");
        }
    }
    let compact = run(21, steps, true, false, 1);
    assert_same(&reference, &compact, "fused without records, 1 thread");
    let two = run(21, steps, true, false, 2);
    assert_same(&reference, &two, "fused, 2 threads");
    let two_full = run(21, steps, true, true, 2);
    assert_same(&reference, &two_full, "fused with records, 2 threads");
}

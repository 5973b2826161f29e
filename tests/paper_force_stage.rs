//! The paper's law through the compact force stage (`core/src/forces/paper.rs`)
//! against the reference stage (`core/src/forces/reference.rs`): same trajectories, forces,
//! torques, states, histories, energies and per-contact records, bit for
//! bit, on 150 polydisperse grains thrown down into the paper's cylinder
//! and compressed by a moving piston that then stops and lets the packing
//! relax (rolling resistance tanθr = 0.05, twisting torque, walls of
//! another material, tens of static, rolling and sliding contacts at once,
//! neighbour rebuilds). Both are also held to a fingerprint recorded from
//! the reference stage, so that a change to the contact terms they share
//! cannot pass unnoticed: a change of the model (docs/model.md) records it
//! anew, and says why in its commit.

mod common;

use granudem::scene::Scene;
use granudem::step::Stepper;
use granudem::world::World;

/// Fingerprint (positions, velocities, spins) after `STEPS` steps, recorded
/// from the reference stage with the pair levers of docs/model.md item 1;
/// the same with the ledger on (the ledger only observes).
const FINGERPRINT: u64 = 0xe101_2c1b_9420_5b4f;
const STEPS: u64 = 30000;
/// The piston stops after this many steps and the packing relaxes.
const PISTON_STOPS: u64 = 20000;

fn scene(ledger: bool) -> Scene {
    let json = serde_json::json!({
        "version": 1,
        "name": "paper_force_stage",
        "materials": {
            "grain": {"youngs_modulus": 2.0e8, "poisson_ratio": 0.25, "density": 2650.0},
            "steel": {"youngs_modulus": 4.0e8, "poisson_ratio": 0.3, "density": 7800.0}
        },
        "contact": {
            "law": "oquendo_munoz_2008",
            "gamma_n": 3.0e6, "mu_k": 0.3, "mu_s": 0.4, "tan_theta_r": 0.05
        },
        "container": {"radius": 0.0087, "material": "steel", "piston": {"z": 0.0145, "velocity": -0.14}},
        "particles": [{
            "material": "grain",
            "source": {
                "kind": "random",
                "count": 150,
                "radius": {"kind": "uniform", "min": 0.0008, "max": 0.0012},
                "region": {"kind": "cylinder", "radius": 0.0087, "z_min": 0.0, "z_max": 0.014},
                "velocity": [0.0, 0.0, -0.3]
            }
        }],
        "time": {"duration": 0.0, "dt_fraction": 0.2},
        "output": {"ledger": ledger},
        "limits": {"max_overlap_fraction": 0.1}
    });
    Scene::from_json(&json.to_string(), "paper_force_stage").unwrap()
}

/// Runs `STEPS` steps through the compact stage (`compact`) or the
/// reference, with the per-contact records at every `records_every`-th step
/// (the last one included) as a driver that observes rarely asks; also
/// returns the most static, rolling and sliding contacts seen at once, and
/// the most particles touching the piston.
fn run(compact: bool, ledger: bool, records_every: u64) -> (World, Stepper, [usize; 4]) {
    let mut w = scene(ledger).build().unwrap().world;
    let mut st = Stepper::new();
    st.forces.path.fast = compact;
    st.prime(&mut w).unwrap();
    let piston = w.walls.iter().position(|x| x.name == "piston").unwrap();
    let nw = w.walls.len();
    let mut most = [0; 4];
    for step in 0..STEPS {
        if step == PISTON_STOPS {
            w.walls[piston].velocity = nalgebra::Vector3::zeros();
        }
        st.forces.path.records = (STEPS - 1 - step) % records_every == 0;
        st.step(&mut w).unwrap();
        if !st.forces.path.records {
            continue;
        }
        let c = st.forces.counts;
        let on_piston = (0..w.particles.len())
            .filter(|i| st.forces.wall[i * nw + piston].touching())
            .count();
        most = [
            most[0].max(c.static_),
            most[1].max(c.rolling),
            most[2].max(c.sliding),
            most[3].max(on_piston),
        ];
    }
    (w, st, most)
}

fn fingerprint(w: &World) -> u64 {
    let p = &w.particles;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in p.position.iter().chain(&p.velocity).chain(&p.angular_velocity) {
        for x in v.iter() {
            h = (h ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

fn bits(v: &[nalgebra::Vector3<f64>]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}

/// The same trajectories, forces, states, records and reductions, bit for
/// bit, and the same ledger (bit for bit with `exact_ledger`).
fn assert_same(a: &(World, Stepper, [usize; 4]), b: &(World, Stepper, [usize; 4]), what: &str) {
    assert_same_but_ledger(a, b, what);
    assert_eq!(a.0.ledger, b.0.ledger, "{what}: ledger");
}

fn assert_same_but_ledger(a: &(World, Stepper, [usize; 4]), b: &(World, Stepper, [usize; 4]), what: &str) {
    let (wa, sa, _) = a;
    let (wb, sb, _) = b;
    let p = |w: &World| {
        [
            bits(&w.particles.position),
            bits(&w.particles.velocity),
            bits(&w.particles.angular_velocity),
            bits(&w.particles.force),
            bits(&w.particles.torque),
        ]
    };
    assert_eq!(p(wa), p(wb), "{what}: positions, velocities, spins, forces, torques");
    assert_eq!(wa.pair_state, wb.pair_state, "{what}: pair states");
    assert_eq!(wa.wall_state, wb.wall_state, "{what}: wall states");
    let h = |v: &[[nalgebra::Vector3<f64>; 2]]| bits(&v.iter().flatten().copied().collect::<Vec<_>>());
    assert_eq!(bits(&wa.pair_history), bits(&wb.pair_history), "{what}: pair histories");
    assert_eq!(bits(&wa.pair_moment), bits(&wb.pair_moment), "{what}: pair moments");
    assert_eq!(h(&wa.wall_history), h(&wb.wall_history), "{what}: wall histories");
    let (fa, fb) = (&sa.forces, &sb.forces);
    assert_eq!(
        fa.elastic_energy.to_bits(),
        fb.elastic_energy.to_bits(),
        "{what}: energy"
    );
    assert_eq!(fa.counts, fb.counts, "{what}: counts");
    assert_eq!(
        fa.max_overlap.0.to_bits(),
        fb.max_overlap.0.to_bits(),
        "{what}: overlap"
    );
    assert_eq!(fa.max_overlap.1, fb.max_overlap.1, "{what}: overlap particle");
    assert_eq!(bits(&fa.wall_total), bits(&fb.wall_total), "{what}: wall totals");
    for (x, y) in fa.wall_mech.iter().zip(&fb.wall_mech) {
        assert_eq!(bits(x), bits(y), "{what}: wall mechanisms");
    }
    for (x, y) in wa.walls.iter().zip(&wb.walls) {
        assert_eq!(bits(&[x.force]), bits(&[y.force]), "{what}: wall force");
        assert_eq!(x.normal_load.to_bits(), y.normal_load.to_bits(), "{what}: wall load");
    }
    // Per-contact records (observers read them).
    for (k, (a, b)) in fa
        .pair
        .iter()
        .chain(&fa.wall)
        .zip(fb.pair.iter().chain(&fb.wall))
        .enumerate()
    {
        assert_eq!(a.touching(), b.touching(), "{what}: record {k}");
        if a.touching() {
            assert_eq!(
                bits(&[a.normal, a.twist, a.tangential, a.moment]),
                bits(&[b.normal, b.twist, b.tangential, b.moment]),
                "{what}: record {k}"
            );
            let s = |r: &granudem::forces::ContactResult| {
                [r.overlap, r.elastic, r.damping, r.energy, r.lever_i, r.lever_j].map(f64::to_bits)
            };
            assert_eq!(s(a), s(b), "{what}: record {k}");
            assert_eq!(a.state, b.state, "{what}: record {k}");
        }
    }
}

#[test]
fn compact_stage_is_bit_identical_to_the_reference_stage() {
    let reference = run(false, false, 1);
    let most = reference.2;
    assert!(
        most.iter().all(|&m| m >= 10),
        "static, rolling, sliding, on the piston at most {most:?}"
    );
    assert!(
        reference.0.neighbours.builds > 10,
        "{} builds",
        reference.0.neighbours.builds
    );
    assert_eq!(
        fingerprint(&reference.0),
        FINGERPRINT,
        "reference stage against the recorded fingerprint"
    );
    let compact = run(true, false, 1);
    assert_same(&reference, &compact, "compact stage");
    // A driver that asks for the records only at the steps it observes (the
    // calibration's checks, `run`'s output rows) gets the same trajectory
    // and, at those steps, the same records: the steps between write none.
    let sparse = run(true, false, 7);
    assert_same(&reference, &sparse, "compact stage, records every 7th step");
    assert_eq!(
        fingerprint(&compact.0),
        FINGERPRINT,
        "compact stage against the recorded fingerprint"
    );
}

/// With the ledger on and the records at every step, the compact stage
/// books every mechanism's work as the reference does, each body its
/// contacts, to the bit (`assert_same` compares the ledgers). At the steps
/// without records it hands its contacts on for the work rates
/// (`forces::WorkRates`) instead: the same trajectory to the bit, and the
/// same work of every mechanism and of the moving piston to round-off.
#[test]
fn compact_stage_keeps_the_reference_ledger() {
    let reference = run(false, true, 1);
    let compact = run(true, true, 1);
    for (name, x) in common::ledger_parts(&reference.0.ledger) {
        assert!(x > 0.0, "{name} booked nothing: {x:e} J");
    }
    assert_same(&reference, &compact, "compact stage, ledger on");
    for every in [7, STEPS] {
        let sparse = run(true, true, every);
        let what = format!("compact stage, ledger on, records every {every}th step");
        assert_same_but_ledger(&reference, &sparse, &what);
        // The piston stops between an evaluation and its closing kick: its
        // contacts' dissipation is booked at its velocity over each kick
        // either way.
        common::assert_ledgers_close(&reference.0.ledger, &sparse.0.ledger, &what);
    }
}

#[test]
fn ledger_runs_keep_the_recorded_trajectory() {
    let (w, _, _) = run(true, true, 1);
    assert_eq!(
        fingerprint(&w),
        FINGERPRINT,
        "ledger on against the recorded fingerprint"
    );
}

//! The fused `hertz_history` force stage (`core/src/forces/fused.rs`, `core/src/forces/fused/lanes.rs`)
//! against the reference stage (`core/src/forces/reference.rs`) on the settle-cylinder
//! scene (the peers' positions, N = 4893):
//! - from the same states (taken along a reference trajectory with
//!   thousands of sticking and sliding contacts), one evaluation of each
//!   gives the same contact states and the same forces, torques, histories,
//!   energy and wall loads to round-off (the fused stage arranges the
//!   algebra differently, so not bit for bit);
//! - the fused stage is bit-identical to itself on 1 and 2 threads, with
//!   and without the full per-contact records (which compute the pairs one
//!   at a time instead of in SIMD lanes), and with the AVX-512 pair pass or
//!   the portable one. That every SIMD width gives the
//!   same bits is a unit test of `core/src/forces/fused/lanes.rs`;
//! - with cdt rolling resistance too, and the ledger of its torques.

mod common;

use granudem::bench::throughput;
use granudem::contact::ContactState;
use granudem::forces::ContactResult;
use granudem::particles::Vec3;
use granudem::step::Stepper;
use granudem::world::World;

/// Runs `steps` steps; `fused` picks the stage, `full` the per-contact
/// records; `snap` is called every `every` steps with the state.
fn run_with(
    layers: usize,
    steps: u64,
    fused: bool,
    full: bool,
    threads: usize,
    every: u64,
    mut snap: impl FnMut(&World, &Stepper) + Send,
) -> (World, Stepper, usize) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let p = throughput::positions(1, layers);
        let mut w = throughput::world(&p, steps, false).unwrap();
        let mut st = Stepper::new();
        st.forces.path.fast = fused;
        st.forces.path.records = full;
        st.prime(&mut w).unwrap();
        let mut most = 0;
        for s in 1..=steps {
            st.step(&mut w).unwrap();
            most = most.max(st.forces.counts.total());
            if s % every == 0 {
                snap(&w, &st);
            }
        }
        (w, st, most)
    })
}

fn run(layers: usize, steps: u64, fused: bool, full: bool, threads: usize) -> (World, Stepper, usize) {
    run_with(layers, steps, fused, full, threads, u64::MAX, |_, _| {})
}

/// The fused stage on the settle scene (N = 4893) edited by `edit`, set up
/// by `setup` before it is primed, then `steps` steps one at a time;
/// the contacts touching at the end.
fn run_edited(
    steps: u64,
    edit: impl FnOnce(&mut serde_json::Value),
    setup: impl FnOnce(&mut World, &mut Stepper),
) -> (World, Stepper, usize) {
    let p = throughput::positions(1, 21);
    let scene = throughput::scene_with(&p, steps, false, edit).unwrap();
    let mut w = scene.build().unwrap().world;
    let mut st = Stepper::new();
    setup(&mut w, &mut st);
    st.prime(&mut w).unwrap();
    for _ in 0..steps {
        st.step(&mut w).unwrap();
    }
    let contacts = st.forces.counts.total();
    (w, st, contacts)
}

fn bits(v: &[Vec3]) -> Vec<[u64; 3]> {
    v.iter()
        .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}

/// Bit-identity of two runs of the fused stage.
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
    assert_eq!(bits(&wa.pair_history), bits(&wb.pair_history), "{what}: pair histories");
    assert_eq!(bits(&wa.pair_moment), bits(&wb.pair_moment), "{what}: pair moments");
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

/// Largest |a − b| over the largest |a|, of two lists of vectors.
fn rel(a: &[Vec3], b: &[Vec3]) -> f64 {
    let scale = a.iter().map(|x| x.norm()).fold(0.0, f64::max);
    let err = a.iter().zip(b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    if err == 0.0 {
        0.0
    } else {
        err / scale
    }
}

/// One evaluation of each stage from the same state.
fn compare_one_evaluation(w: &World, st: &Stepper, tol: f64) -> usize {
    let eval = |fused: bool| {
        let (mut w, mut st) = (w.clone(), st.clone());
        st.forces.path.fast = fused;
        st.forces.path.records = true;
        // The ledger's sums by mechanism are compared too.
        w.ledger_enabled = true;
        let dt = w.dt;
        st.forces.evaluate(&mut w, dt).unwrap();
        (w, st)
    };
    let (wr, sr) = eval(false);
    let (wf, sf) = eval(true);
    assert_eq!(wr.pair_state, wf.pair_state, "pair states");
    assert_eq!(wr.wall_state, wf.wall_state, "wall states");
    // The law has no moments: the reference stage leaves them zero, the
    // fused one keeps none.
    assert!(wr.pair_moment.iter().all(|m| *m == Vec3::zeros()), "pair moments");
    assert!(wf.pair_moment.is_empty(), "the fused stage keeps no pair moments");
    assert_eq!(sr.forces.counts, sf.forces.counts);
    let e = [
        ("forces", rel(&wr.particles.force, &wf.particles.force)),
        ("torques", rel(&wr.particles.torque, &wf.particles.torque)),
        ("pair histories", rel(&wr.pair_history, &wf.pair_history)),
        (
            "wall histories",
            rel(
                &wr.wall_history.iter().map(|h| h[0]).collect::<Vec<_>>(),
                &wf.wall_history.iter().map(|h| h[0]).collect::<Vec<_>>(),
            ),
        ),
        (
            "wall forces",
            rel(
                &wr.walls.iter().map(|x| x.force).collect::<Vec<_>>(),
                &wf.walls.iter().map(|x| x.force).collect::<Vec<_>>(),
            ),
        ),
        (
            "energy",
            rel(
                &[Vec3::x() * sr.forces.elastic_energy],
                &[Vec3::x() * sf.forces.elastic_energy],
            ),
        ),
        (
            "worst overlap",
            rel(
                &[Vec3::x() * sr.forces.max_overlap.0],
                &[Vec3::x() * sf.forces.max_overlap.0],
            ),
        ),
    ];
    let flat = |m: &[[Vec3; granudem::forces::MECHANISMS]]| m.iter().flatten().copied().collect::<Vec<_>>();
    let (fr, ff) = (&sr.forces, &sf.forces);
    let e = e.into_iter().chain([
        ("ledger forces", rel(&flat(&fr.mech_force), &flat(&ff.mech_force))),
        ("ledger torques", rel(&flat(&fr.mech_torque), &flat(&ff.mech_torque))),
        ("ledger wall forces", rel(&flat(&fr.wall_mech), &flat(&ff.wall_mech))),
        ("wall totals", rel(&fr.wall_total, &ff.wall_total)),
    ]);
    assert!(
        ff.mech_force.len() == w.particles.len() && ff.wall_mech.len() == w.walls.len(),
        "the fused stage booked the ledger"
    );
    for (what, err) in e {
        eprintln!("{what}: {err:.2e}");
        assert!(err <= tol, "{what}: relative difference {err:.3e} > {tol:.0e}");
    }
    sr.forces.counts.total()
}

#[test]
fn fused_stage_agrees_with_the_reference_stage_to_round_off() {
    // 3000 steps: the bottom layers hit the floor and each other (thousands
    // of contacts, sticking and sliding, several neighbour rebuilds).
    let mut checked = Vec::new();
    let reference = run_with(21, 3000, false, true, 1, 600, |w, st| {
        checked.push(compare_one_evaluation(w, st, 1e-12));
        let c = st.forces.counts;
        checked.push(c.static_.min(c.sliding));
    });
    assert!(reference.2 > 1000, "at most {} contacts", reference.2);
    assert!(reference.0.neighbours.builds > 1);
    assert_eq!(checked.len(), 10);
    // The last states compared had thousands of contacts, both sticking and sliding.
    assert!(checked[8] > 1000 && checked[9] > 0, "{checked:?}");
    let c = reference.1.forces.counts;
    assert!(c.static_ > 0 && c.sliding > 0, "{c:?}");
    assert!(reference.0.pair_state.contains(&ContactState::Static));
}

#[test]
fn fused_stage_is_bit_identical_on_any_thread_count_with_or_without_records() {
    let steps = 1500;
    let one = run(21, steps, true, false, 1);
    assert!(one.2 > 1000, "at most {} contacts", one.2);
    let full = run(21, steps, true, true, 1);
    assert_same(&one, &full, "records on, 1 thread");
    let two = run(21, steps, true, false, 2);
    assert_same(&one, &two, "2 threads");
    let two_full = run(21, steps, true, true, 2);
    assert_same(&one, &two_full, "records on, 2 threads");
    // The per-contact records are those of the reference's layout.
    for (k, r) in full.1.forces.pair.iter().enumerate() {
        assert_eq!(r.touching(), full.0.pair_state[k] != ContactState::Open, "pair {k}");
    }
}

/// Two grain materials (every other particle stiffer and lighter, the
/// walls of a third): each lane takes its pair's own law constants. The
/// lanes against the pairs and walls one at a time with their records bit
/// for bit, and the fused stage
/// against the reference stage to round-off, after the bed has formed
/// contacts of all three kinds of material pair.
#[test]
fn fused_stage_with_several_materials() {
    let steps = 1500;
    let run = |records: bool| {
        let edit = |s: &mut serde_json::Value| {
            let grain = s["materials"]["grain"].clone();
            let mut hard = grain.clone();
            hard["youngs_modulus"] = serde_json::json!(2e7);
            hard["density"] = serde_json::json!(1500.0);
            let mut wall = grain.clone();
            wall["youngs_modulus"] = serde_json::json!(1e7);
            s["materials"]["hard"] = hard;
            s["materials"]["steel"] = wall;
            let list = s["particles"][0]["source"]["particles"].as_array().unwrap().clone();
            let group = |material: &str, odd: usize| {
                let mine: Vec<_> = list.iter().skip(odd).step_by(2).cloned().collect();
                serde_json::json!({"material": material, "source": {"kind": "explicit", "particles": mine, "allow_overlap": true}})
            };
            s["particles"] = serde_json::json!([group("grain", 0), group("hard", 1)]);
            s["container"]["material"] = serde_json::json!("steel");
        };
        run_edited(steps, edit, |w, st| {
            assert_eq!(w.materials.len(), 3);
            st.forces.path.records = records;
        })
    };
    let lanes = run(false);
    assert!(lanes.2 > 1000, "{} contacts", lanes.2);
    // Pairs of every material pair touch.
    let (w, m) = (&lanes.0, &lanes.0.particles.material);
    let mut kinds = std::collections::BTreeSet::new();
    for (k, p) in w.neighbours.pairs.iter().enumerate() {
        if w.pair_state[k] != ContactState::Open {
            kinds.insert((
                m[p[0] as usize].min(m[p[1] as usize]),
                m[p[0] as usize].max(m[p[1] as usize]),
            ));
        }
    }
    assert_eq!(kinds.len(), 3, "{kinds:?}");
    assert_same(&lanes, &run(true), "several materials, records on");
    compare_one_evaluation(&lanes.0, &lanes.1, 1e-12);
}

/// Without friction (μ = 0 between grains and on the walls) the batches
/// gather no spins and no springs: the law reads neither. From a bed whose
/// grains all spin (nothing stops them without friction), the lanes
/// against the pairs and walls one at a time with their records, bit for
/// bit, and against the reference stage to round-off, after the bed has
/// formed its contacts.
#[test]
fn frictionless_bed_lanes_against_one_at_a_time_and_the_reference() {
    let steps = 1500;
    let run = |full: bool| {
        let edit = |s: &mut serde_json::Value| {
            s["contact"]["mu"] = serde_json::json!(0.0);
            s["contact"]["mu_wall"] = serde_json::json!(0.0);
        };
        spinning(steps, edit, full)
    };
    let lanes = run(false);
    assert!(lanes.2 > 1000, "{} contacts", lanes.2);
    assert!(lanes.1.forces.counts.wall > 0, "{:?}", lanes.1.forces.counts);
    assert!(lanes.0.particles.angular_velocity.iter().all(|w| w.norm() > 1.0));
    assert_same(&lanes, &run(true), "frictionless, records on");
    compare_one_evaluation(&lanes.0, &lanes.1, 1e-12);
}

/// cdt rolling resistance (μr = 0.05 between grains, 0.1 on the walls):
/// the lanes add each contact's rolling torque to its bodies' torques. The
/// lanes against the pairs and walls one at a time with their records, bit
/// for bit, and against the reference stage (`contact::rolling_cdt_ai_2011`
/// in the composed law) to round-off, after the bed has formed its
/// contacts; a spinning bed, so that every contact rolls.
#[test]
fn rolling_resistance_lanes_against_one_at_a_time_and_the_reference() {
    let steps = 1500;
    let run = |full: bool| spinning(steps, rolling, full);
    let lanes = run(false);
    assert!(lanes.2 > 1000, "{} contacts", lanes.2);
    assert!(lanes.1.forces.counts.wall > 0, "{:?}", lanes.1.forces.counts);
    // The records' moments are the rolling torques.
    let full = run(true);
    assert_same(&lanes, &full, "rolling resistance, records on");
    let rolling_count = |records: &[ContactResult]| {
        records
            .iter()
            .filter(|r| r.touching() && r.moment != Vec3::zeros())
            .count()
    };
    let (rolling_pairs, rolling_walls) = (rolling_count(&full.1.forces.pair), rolling_count(&full.1.forces.wall));
    assert!(
        rolling_pairs > 1000 && rolling_walls > 0,
        "{rolling_pairs} pairs, {rolling_walls} walls roll"
    );
    compare_one_evaluation(&lanes.0, &lanes.1, 1e-12);
}

/// [`run_edited`] with every grain spinning ([`spin`]), the per-contact
/// records on or off.
fn spinning(steps: u64, edit: impl FnOnce(&mut serde_json::Value), records: bool) -> (World, Stepper, usize) {
    run_edited(steps, edit, |w, st| {
        spin(w);
        st.forces.path.records = records;
    })
}

/// Every grain spinning, about 50 rad/s about axes that differ grain to grain.
fn spin(w: &mut World) {
    for (i, om) in w.particles.angular_velocity.iter_mut().enumerate() {
        let a = i as f64;
        *om = Vec3::new((0.7 * a).sin(), (1.3 * a).cos(), (0.3 * a).sin()) * 50.0;
    }
}

/// The settle scene's contact law with cdt rolling resistance.
fn rolling(s: &mut serde_json::Value) {
    s["contact"]["mu_r"] = serde_json::json!(0.05);
    s["contact"]["mu_r_wall"] = serde_json::json!(0.1);
}

/// The settle scene edited by `edit`, with the energy ledger kept, `steps`
/// steps through `Stepper::steps` (records on or off throughout) on
/// `threads` threads; the piston stopped after `stop` steps where given.
fn run_ledger(
    steps: u64,
    records: bool,
    threads: usize,
    edit: fn(&mut serde_json::Value),
    stop: Option<u64>,
) -> (World, Stepper) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let p = throughput::positions(1, 21);
        let mut w = throughput::scene_with(&p, steps, true, edit)
            .unwrap()
            .build()
            .unwrap()
            .world;
        let mut st = Stepper::new();
        st.forces.path.records = records;
        st.prime(&mut w).unwrap();
        let first = stop.unwrap_or(steps).min(steps);
        st.steps(&mut w, first).unwrap();
        if stop.is_some() {
            let piston = w.walls.iter().position(|x| x.name == "piston").unwrap();
            w.walls[piston].velocity = Vec3::zeros();
        }
        st.steps(&mut w, steps - first).unwrap();
        (w, st)
    })
}

/// Without the per-contact records the fused stage books the ledger from
/// each evaluation's work rates (contact by contact, `forces::WorkRates`)
/// instead of each body's sums by mechanism from the records: the same
/// trajectory to the bit, and the same work of every mechanism to
/// round-off (summed in another order); on two threads the same bits as
/// on one. `edit` sets the scene and `stop` stops its piston (see
/// [`run_ledger`]); returns the ledger.
fn assert_ledgers_agree(steps: u64, edit: fn(&mut serde_json::Value), stop: Option<u64>) -> granudem::world::Ledger {
    let (wr, sr) = run_ledger(steps, true, 1, edit, stop);
    let (wf, _) = run_ledger(steps, false, 1, edit, stop);
    assert_eq!(bits(&wr.particles.position), bits(&wf.particles.position), "positions");
    assert_eq!(bits(&wr.particles.velocity), bits(&wf.particles.velocity), "velocities");
    assert!(
        sr.forces.counts.sliding > 0 && sr.forces.counts.static_ > 0,
        "{:?}",
        sr.forces.counts
    );
    let a = &wr.ledger;
    assert!(a.normal_damping > 0.0 && a.sliding > 0.0, "{a:?}");
    common::assert_ledgers_close(a, &wf.ledger, "records against work rates");
    let (w2, _) = run_ledger(steps, false, 2, edit, stop);
    assert_eq!(
        bits(&w2.particles.position),
        bits(&wf.particles.position),
        "two threads: positions"
    );
    assert_eq!(w2.ledger, wf.ledger, "two threads: ledger");
    wr.ledger
}

#[test]
fn ledger_from_work_rates_books_what_the_records_book() {
    // The bottom layers land, pile, stick and slide.
    assert_ledgers_agree(3000, |_| {}, None);
}

/// The same with cdt rolling resistance: each contact's rolling torque is
/// booked as `rolling`, from its own row of the work rates.
#[test]
fn ledger_from_work_rates_with_rolling_resistance() {
    let ledger = assert_ledgers_agree(3000, rolling, None);
    assert!(ledger.rolling > 0.0, "the cdt torques dissipate: {ledger:?}");
}

/// The same with a piston coming down onto the falling column: the work of
/// a moving wall, and the dissipation at its contacts, which move with it.
/// The piston stops after 900 steps, while it strikes the top grains
/// (they touch it from about step 850 to 950), between an evaluation and
/// its kicks: its contacts' dissipation is booked at its velocity over each
/// kick either way (booked at the evaluation's velocity, the damping's
/// work differs by 1.2e-8 J of 4.2e-4 J, and this test fails).
#[test]
fn ledger_from_work_rates_with_a_moving_piston() {
    let top = throughput::positions(1, 21)
        .iter()
        .map(|p| p[2] + p[3])
        .fold(0.0, f64::max);
    assert!(
        (top - 0.044).abs() < 1e-4,
        "the column's top {top} m moved: set the piston again"
    );
    let ledger = assert_ledgers_agree(
        3000,
        |s| {
            s["container"]["piston"] = serde_json::json!({"z": 0.0445, "velocity": -0.1});
        },
        Some(900),
    );
    assert!(ledger.wall_work > 0.0, "the piston pushes on the grains: {ledger:?}");
}

/// A composed law (LIGGGHTS' Hertz force, a damped Cundall–Strack spring,
/// SDS rolling resistance) takes the one pass (`reference::evaluate_one_pass`),
/// which without the records hands its contacts on for the work rates too:
/// the same trajectory and the same ledger to round-off as its per-body
/// booking, with the piston's work and stop as above.
#[test]
fn ledger_from_work_rates_of_a_composed_law_with_a_moving_piston() {
    let ledger = assert_ledgers_agree(
        3000,
        |s| {
            s["contact"] = serde_json::json!({
                "law": "terms",
                "normal": {"term": "liggghts_hertz", "restitution": 0.5},
                "tangential": {"term": "cundall_strack_1979", "mu": 0.5, "damping_restitution": 0.5},
                "rolling": {"term": "sds_luding_2008", "k_roll": 100.0, "gamma_roll": 0.0, "mu_roll": 0.05},
            });
            s["container"]["piston"] = serde_json::json!({"z": 0.0445, "velocity": -0.1});
        },
        Some(900),
    );
    assert!(ledger.wall_work > 0.0, "the piston pushes on the grains: {ledger:?}");
    assert!(ledger.rolling > 0.0, "the SDS torques dissipate: {ledger:?}");
}

/// A bed of eight layers thrown at the floor at 1 m/s: its lists are
/// outrun within two evaluations while it flies (10 µm a step against
/// an allowance of 9.8 µm at the narrowest margin), and last longer
/// once it has come to rest, so the margin takes all three scales; the
/// run is bit for bit the one without lists (the per-contact records
/// on: every candidate tested at every evaluation).
#[test]
fn near_margin_follows_the_motion_and_changes_no_bit() {
    let p = throughput::positions(1, 8);
    let run = |full: bool| {
        let mut w = throughput::world(&p, 10000, false).unwrap();
        for v in w.particles.velocity.iter_mut() {
            v.z = -1.0;
        }
        // The impact overlaps more than the scene's bound, set from
        // a fall from rest.
        w.max_overlap_fraction = 0.25;
        let mut st = Stepper::new();
        st.forces.path.records = full;
        st.prime(&mut w).unwrap();
        let mut scales = vec![];
        for _ in 0..100 {
            st.steps(&mut w, 100).unwrap();
            scales.push(st.forces.fused.near_scale());
        }
        (w, scales)
    };
    let (lists, scales) = run(false);
    let (full, _) = run(true);
    for s in [1, 2, 4] {
        assert!(scales.contains(&s), "scale {s} never taken: {scales:?}");
    }
    let (a, b) = (&lists.particles, &full.particles);
    assert_eq!(bits(&a.position), bits(&b.position), "positions");
    assert_eq!(bits(&a.velocity), bits(&b.velocity), "velocities");
    assert_eq!(bits(&a.angular_velocity), bits(&b.angular_velocity), "spins");
    assert_eq!(bits(&lists.pair_history), bits(&full.pair_history), "pair histories");
}

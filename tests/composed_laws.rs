//! Laws composed of terms (`contact::terms`, scene `law = "terms"`):
//! - `hertz_history` is its own combination of terms: the same scene with
//!   the law spelled out term by term gives the same trajectory to the bit;
//! - a combination that no named law is (the paper's eq. 1 with a
//!   Cundall–Strack spring and the spring–dashpot–slider rolling
//!   resistance) keeps the energy ledger closed, with the integrator's dt²
//!   convergence, and its one-pass stage gives the two passes' bits.
//!
//! Its impacts against a direct integration and its rolling on an incline
//! against closed forms are validation rows (`chung_ooi/*,eq1+cundall_strack`,
//! `incline/eq1+cundall_strack+sds`, docs/validation.md).

mod common;

use granudem::observe::observe;
use granudem::timestep::DEFAULT_FRACTION;
use serde_json::{json, Value};

/// The 600-sphere pour with `contact`, for `duration` s at `fraction`:
/// its positions and angular velocities at the end, and the observation.
fn pour(contact: Value, duration: f64, fraction: f64) -> (Vec<[f64; 6]>, granudem::observe::Observation) {
    pour_on(contact, duration, fraction, true)
}

/// [`pour`], on the fast stages (`fast`, the default) or the reference
/// stage alone.
fn pour_on(
    contact: Value,
    duration: f64,
    fraction: f64,
    fast: bool,
) -> (Vec<[f64; 6]>, granudem::observe::Observation) {
    pour_with(contact, duration, fraction, fast, true)
}

/// [`pour_on`], with the per-contact records at every step (`records`) or
/// only at the last, as `run` takes them between two observations.
fn pour_with(
    contact: Value,
    duration: f64,
    fraction: f64,
    fast: bool,
    records: bool,
) -> (Vec<[f64; 6]>, granudem::observe::Observation) {
    let mut scene = common::example("pour_cylinder");
    scene["contact"] = contact;
    scene["time"]["dt_fraction"] = fraction.into();
    scene["time"]["duration"] = duration.into();
    let built = common::build(&scene);
    let mut world = built.world;
    let mut stepper = granudem::step::Stepper::new();
    stepper.forces.path.fast = fast;
    stepper.prime(&mut world).unwrap();
    for k in 1..=built.timing.steps {
        stepper.forces.path.records = records || k == built.timing.steps;
        stepper.step(&mut world).unwrap();
    }
    let p = &world.particles;
    let state = (0..p.len())
        .map(|i| {
            let (x, w) = (p.position[i], p.angular_velocity[i]);
            [x.x, x.y, x.z, w.x, w.y, w.z]
        })
        .collect();
    (state, observe(&world, &stepper, 0))
}

/// On the reference stage (the terms' own code) and on the fast stages
/// (where the spelled law takes `hertz_history`'s fused stage: the two
/// stages differ in the last bits, so equal runs took the same one).
#[test]
fn hertz_history_is_its_combination_of_terms() {
    let named = json!({"law": "hertz_history", "restitution": 0.5, "mu": 0.4, "mu_r": 0.05, "limit_force": true});
    let spelled = json!({
        "law": "terms",
        "normal": {"term": "liggghts_hertz", "restitution": 0.5, "limit_force": true},
        "tangential": {"term": "cundall_strack_1979", "mu": 0.4, "damping_restitution": 0.5},
        "rolling": {"term": "cdt_ai_2011", "mu_r": 0.05},
    });
    let touching = |o: &granudem::observe::Observation| o.contacts.static_ + o.contacts.rolling + o.contacts.sliding;
    let mut ends = Vec::new();
    for fast in [false, true] {
        let (a, oa) = pour_on(named.clone(), 0.04, DEFAULT_FRACTION, fast);
        let (b, ob) = pour_on(spelled.clone(), 0.04, DEFAULT_FRACTION, fast);
        assert!(touching(&oa) > 100, "the grains must have landed: {:?}", oa.contacts);
        assert_eq!(oa.contacts, ob.contacts);
        let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "fast {fast}: {differ} of {} grains differ", a.len());
        ends.push(a);
    }
    // The two stages are two codes: the fused one's trajectory is not the
    // reference's bits (else the fast runs may not have taken it).
    assert_ne!(ends[0], ends[1], "the fast stages ran the reference stage");
}

/// The paper's eq. 1, a Cundall–Strack spring and SDS rolling resistance:
/// a combination no named law is.
fn eq1_spring_sds() -> Value {
    json!({
        "law": "terms",
        "normal": {"term": "oquendo_munoz_2008", "gamma_n": 2e6},
        "tangential": {"term": "cundall_strack_1979", "mu": 0.4},
        "rolling": {"term": "sds_luding_2008", "k_roll": 500.0, "gamma_roll": 0.01, "mu_roll": 0.05},
    })
}

/// A composed law that is no named one runs, on the fast path, in one
/// serial pass (`reference::evaluate_one_pass`): the reference stage's two
/// passes' bits, the ledger's too where the records are written; between
/// records the ledger is booked from the contacts' work rates, which agree
/// with the per-body booking to round-off.
#[test]
fn one_pass_gives_the_two_passes_bits() {
    let contact = eq1_spring_sds();
    let (a, oa) = pour_on(contact.clone(), 0.04, DEFAULT_FRACTION, true);
    let (b, ob) = pour_on(contact.clone(), 0.04, DEFAULT_FRACTION, false);
    // Without the records the one pass tests each wall only against the
    // particles near it (the same bits), and hands its contacts on for
    // the ledger's work rates.
    let (c, oc) = pour_with(contact, 0.04, DEFAULT_FRACTION, true, false);
    assert_eq!(oc.contacts, ob.contacts);
    assert!(c == b, "records at the last step only: not the two passes' bits");
    assert_ne!(oc.ledger, ob.ledger, "the work rates booked the ledger");
    common::assert_ledgers_close(&oc.ledger, &ob.ledger, "work rates against the per-body booking");
    // The same with a tangential damping (LIGGGHTS' Hertz, a damped
    // Cundall–Strack spring, SDS rolling), which the work rates book as
    // damping with the normal one.
    let damped = json!({
        "law": "terms",
        "normal": {"term": "liggghts_hertz", "restitution": 0.5},
        "tangential": {"term": "cundall_strack_1979", "mu": 0.4, "damping_restitution": 0.5},
        "rolling": {"term": "sds_luding_2008", "k_roll": 500.0, "gamma_roll": 0.01, "mu_roll": 0.05},
    });
    let (d, od) = pour_with(damped.clone(), 0.04, DEFAULT_FRACTION, true, false);
    let (e, oe) = pour_on(damped, 0.04, DEFAULT_FRACTION, false);
    assert!(
        d == e,
        "damped spring, records at the last step only: not the two passes' bits"
    );
    assert!(
        oe.ledger.rolling > 0.0 && oe.ledger.normal_damping > 0.0,
        "{:?}",
        oe.ledger
    );
    common::assert_ledgers_close(
        &od.ledger,
        &oe.ledger,
        "damped spring: work rates against the per-body booking",
    );
    assert!(
        oa.contacts.sliding + oa.contacts.static_ > 30,
        "the grains must have landed: {:?}",
        oa.contacts
    );
    assert_eq!(oa.contacts, ob.contacts);
    let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert_eq!(differ, 0, "{differ} of {} grains differ", a.len());
    assert!(oa.ledger.rolling > 0.0 && oa.ledger.sliding > 0.0, "{:?}", oa.ledger);
    assert_eq!(oa.ledger, ob.ledger);
}

#[test]
fn a_new_combination_keeps_the_ledger_closed() {
    let contact = eq1_spring_sds();
    let (_, o1) = pour(contact.clone(), 0.04, DEFAULT_FRACTION);
    let (_, o2) = pour(contact, 0.04, DEFAULT_FRACTION / 2.0);
    let (c1, c2) = (o1.closure_rel, o2.closure_rel);
    println!(
        "closure {c1:.3e}, at dt/2 {c2:.3e}, ratio {:.2}; ledger {:?}",
        c1 / c2,
        o1.ledger
    );
    assert!(
        o1.contacts.sliding + o1.contacts.static_ > 30,
        "the grains must have landed: {:?}",
        o1.contacts
    );
    for (name, w) in [
        ("normal damping", o1.ledger.normal_damping),
        ("sliding", o1.ledger.sliding),
        ("rolling", o1.ledger.rolling),
    ] {
        assert!(w > 0.0, "{name} must dissipate in this scene (ledger {w:.3e} J)");
    }
    assert!(
        c1.abs() < 1e-4,
        "closure at the default dt: {c1:.3e} of the initial energy > 1e-4"
    );
    assert!(
        (3.2..5.0).contains(&(c1 / c2)),
        "halving dt divided the closure error by {:.2}, not ~4 (dt²)",
        c1 / c2
    );
}

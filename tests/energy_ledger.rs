//! §O: the energy ledger of the 600-sphere pour (damped, frictional,
//! rolling) closes at the default time step, and its closure error is the
//! integrator's: it falls as dt² when dt is halved twice.

mod common;

use granudem::observe::observe;
use granudem::timestep::DEFAULT_FRACTION;

/// Closure error (relative to the initial energy) after the first 40 ms of
/// the pour (the lowest grains land, pile and roll), and the ledger.
fn closure(fraction: f64) -> (f64, granudem::world::Ledger) {
    let mut scene = common::example("pour_cylinder");
    scene["time"]["dt_fraction"] = fraction.into();
    scene["time"]["duration"] = 0.04.into();
    let (world, stepper) = common::run_to_end(&scene);
    let obs = observe(&world, &stepper, 0);
    (obs.closure_rel, obs.ledger)
}

#[test]
fn ledger_closes_and_converges_as_dt_squared() {
    let f0 = DEFAULT_FRACTION;
    let (c1, ledger) = closure(f0);
    let (c2, _) = closure(f0 / 2.0);
    let (c3, _) = closure(f0 / 4.0);
    let (r1, r2) = (c1 / c2, c2 / c3);
    println!("closure at dt fraction {f0}: {c1:.3e}; /2: {c2:.3e}; /4: {c3:.3e}; ratios {r1:.2} {r2:.2}");
    println!("ledger: {ledger:?}");
    for (name, w) in [
        ("normal damping", ledger.normal_damping),
        ("sliding", ledger.sliding),
        ("rolling", ledger.rolling),
        ("twist", ledger.twist),
    ] {
        assert!(w > 0.0, "{name} must dissipate in this scene (ledger {w:.3e} J)");
    }
    assert!(
        c1.abs() < 1e-4,
        "closure at the default dt: {c1:.3e} of the initial energy > 1e-4"
    );
    // dt² gives 4 per halving; a leak that does not shrink gives ~1.
    for (r, which) in [(r1, "first"), (r2, "second")] {
        assert!(
            (3.2..5.0).contains(&r),
            "{which} halving of dt divided the closure error by {r:.2}, not ~4 (dt²)"
        );
    }
}

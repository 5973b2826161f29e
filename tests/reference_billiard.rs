//! Draw shot: granudem's `hertz_history` law against LIGGGHTS (cdt / no rolling, tangential damping on / off)
//! and LAMMPS (reference/billiard). Metrics: RMS of the x, v_x, ω_y curve differences over their scales and the
//! summary quantities; tolerances in `granudem::reference::billiard`.

mod common;

#[test]
fn reference_billiard() {
    let rows = granudem::reference::billiard().expect("comparison runs");
    let table = common::check_comparisons(&rows);
    insta::assert_snapshot!("reference_billiard", table);
}

/// The ledger with the `hertz_history` law: every force is booked to a
/// mechanism, so E(t) + dissipated − E(0) stays at the integrator's error
/// of the conservative forces (here tiny: gravity and a static Hertz
/// overlap), while the spring, damping and cdt work is in the ledger.
#[test]
fn hertz_history_ledger_closes() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/reference/billiard/scene.json");
    let mut scene: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    scene["contact"]["tangential_damping"] = serde_json::json!(true);
    let s = granudem::scene::Scene::from_json(&scene.to_string(), "billiard").unwrap();
    let mut world = s.build().unwrap().world;
    let mut stepper = granudem::step::Stepper::new();
    stepper.prime(&mut world).unwrap();
    let e0 = granudem::observe::total_energy(&world);
    for _ in 0..50_000 {
        stepper.step(&mut world).unwrap();
    }
    let closure = granudem::observe::closure(&world, &stepper);
    let l = world.ledger;
    let lost = e0 - granudem::observe::total_energy(&world);
    println!("E0 {e0:.6e} J, lost {lost:.6e} J, ledger {l:?}, closure {closure:.3e} J");
    assert!(
        lost > 0.1 * e0,
        "the draw shot dissipates most of its energy: lost {lost:.3e} of {e0:.3e} J"
    );
    assert!(l.sliding > 0.0 && l.rolling > 0.0 && l.normal_damping > 0.0, "{l:?}");
    assert!(
        closure.abs() < 1e-6 * e0,
        "ledger closure {closure:.3e} J beyond 1e-6 of E0 = {e0:.3e} J"
    );
}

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
    let closure = stepper.closure(&world);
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

/// `hertz_history` under PEFRL: the spring ξ is advanced by the time
/// drifted since the previous evaluation, so PEFRL's four stages add
/// v_t h per step in all, as Verlet's one (before, each stage added v_t dt:
/// a spring four times too stiff, which the scene parser refused). A
/// sphere on a plane launched at 1 mm/s with μ = 1 sticks and its contact
/// slip oscillates on the spring: same crossing times with both.
#[test]
fn hertz_history_spring_is_the_same_under_pefrl_and_verlet() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/reference/billiard/scene.json");
    let base: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let crossings = |integrator: &str| {
        let mut sc = base.clone();
        sc["contact"]["mu"] = serde_json::json!(1.0);
        sc["contact"]["mu_r"] = serde_json::json!(0.0);
        sc["contact"]["restitution"] = serde_json::json!(1.0);
        let p = &mut sc["particles"][0]["source"]["particles"][0];
        p["velocity"] = serde_json::json!([1e-3, 0.0, 0.0]);
        p["angular_velocity"] = serde_json::json!([0.0, 0.0, 0.0]);
        sc["time"]["integrator"] = serde_json::json!(integrator);
        sc["time"]["dt"] = serde_json::json!(2e-6);
        let s = granudem::scene::Scene::from_json(&sc.to_string(), "spring").unwrap();
        let mut world = s.build().unwrap().world;
        let mut stepper = granudem::step::Stepper::new();
        stepper.prime(&mut world).unwrap();
        let slip = |w: &granudem::world::World| w.particles.velocity[0].x - 0.005 * w.particles.angular_velocity[0].y;
        let mut prev = slip(&world);
        let mut out = Vec::new();
        while out.len() < 4 {
            stepper.step(&mut world).unwrap();
            let s = slip(&world);
            if (prev > 0.0) != (s > 0.0) {
                out.push(world.time);
            }
            prev = s;
            assert!(world.time < 0.02, "no slip oscillation with {integrator}");
        }
        out
    };
    let (v, p) = (crossings("verlet"), crossings("pefrl"));
    println!("slip sign changes, verlet {v:?}, pefrl {p:?}");
    for (a, b) in v.iter().zip(&p) {
        assert!((a - b).abs() < 1.5 * 2e-6, "verlet {v:?} vs pefrl {p:?}");
    }
}

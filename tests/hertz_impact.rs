//! §E2: elastic Hertz impact of a sphere on a plane against the closed form.

mod common;

use granudem::closed_form::hertz::hertz_impact;
use granudem::step::Stepper;

/// Runs the example impact at speed `v0`; returns (h_max, t_c, rebound speed)
/// measured, and (h_max, t_c) of the closed form.
fn impact(v0: f64) -> ((f64, f64, f64), (f64, f64)) {
    let mut scene = common::example("hertz_impact");
    scene["particles"][0]["source"]["particles"][0]["velocity"] = serde_json::json!([0.0, 0.0, -v0]);
    let built = common::build(&scene);
    let mut world = built.world;
    let (m, r) = (world.particles.mass[0], world.particles.radius[0]);
    let e_star = world.e_star(0, 0);
    let theory = hertz_impact(m, r, e_star, v0);
    // Run long enough for the contact and a little flight.
    world.dt = theory.1 / 1000.0;
    let mut stepper = Stepper::new();
    stepper.prime(&mut world).unwrap();
    let gap = |w: &granudem::world::World| w.particles.position[0].z - r;
    let (mut t_in, mut t_out) = (None, None);
    let mut h_max: f64 = 0.0;
    let mut prev = (world.time, gap(&world));
    while t_out.is_none() {
        stepper.step(&mut world).unwrap();
        let g = gap(&world);
        h_max = h_max.max(-g);
        // Contact starts and ends where the gap crosses zero; between steps
        // the motion there is free flight, so linear interpolation is exact
        // up to the force's h^{3/2} onset.
        if t_in.is_none() && g < 0.0 {
            t_in = Some(prev.0 + (world.time - prev.0) * prev.1 / (prev.1 - g));
        }
        if t_in.is_some() && g > 0.0 && prev.1 <= 0.0 {
            t_out = Some(prev.0 + (world.time - prev.0) * (-prev.1) / (g - prev.1));
        }
        prev = (world.time, g);
        assert!(world.time < 10.0 * theory.1, "no rebound");
    }
    // One more step of free flight so the velocity is the rebound speed.
    stepper.step(&mut world).unwrap();
    let rebound = world.particles.velocity[0].z;
    ((h_max, t_out.unwrap() - t_in.unwrap(), rebound), theory)
}

#[test]
fn elastic_impact_matches_hertz() {
    for &v0 in &[0.1, 1.0, 5.0] {
        let ((h, tc, vr), (h_th, tc_th)) = impact(v0);
        let (eh, et, ev) = (common::rel(h, h_th), common::rel(tc, tc_th), common::rel(vr, v0));
        println!("v0 {v0}: h_max {h:.6e} vs {h_th:.6e} ({eh:.2e}); t_c {tc:.6e} vs {tc_th:.6e} ({et:.2e}); rebound {vr:.9} ({ev:.2e})");
        assert!(
            eh < 1e-3,
            "h_max at v0 = {v0}: measured {h:.6e} expected {h_th:.6e} (rel {eh:.2e} > 1e-3)"
        );
        assert!(
            et < 1e-3,
            "t_c at v0 = {v0}: measured {tc:.6e} expected {tc_th:.6e} (rel {et:.2e} > 1e-3)"
        );
        assert!(
            ev < 1e-6,
            "rebound speed at v0 = {v0}: measured {vr:.9} expected {v0} (rel {ev:.2e} > 1e-6)"
        );
    }
}

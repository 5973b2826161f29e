//! §E6–§E7: a small oedometric compression — e falls with p, the boundary
//! and Love–Weber pressures agree, the Bauer fit converges; its rounded
//! summary is a snapshot.

use granudem::calibrate::experiment::Experiment;
use granudem::calibrate::sweep::run_point;

fn sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let m = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * m).round() / m
}

#[test]
fn small_compression_is_monotone_holds_together_and_fits() {
    let text = std::fs::read_to_string(format!(
        "{}/tests/fixtures/calibration_small.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let exp = Experiment::from_json(&text).unwrap();
    let base = exp.points().unwrap().into_iter().find(|p| p.base).unwrap();
    let r = run_point(&exp, &base).unwrap();
    for c in &r.curve {
        println!(
            "target {:.3e} p {:.4e} LW {:.4e} e {:.5} Z {:.2} I {:.1e} drag {:.2}% converged {} quasi-static {}",
            c.target_pa,
            c.p_pa,
            c.p_love_weber_pa,
            c.e,
            c.coordination,
            c.inertial_number,
            100.0 * c.drag_stress_pa / c.p_pa,
            c.converged,
            c.quasi_static
        );
    }
    for w in r.curve.windows(2) {
        assert!(
            w[1].e < w[0].e,
            "e must fall as p rises: {} at {:.3e} Pa then {} at {:.3e} Pa",
            w[0].e,
            w[0].p_pa,
            w[1].e,
            w[1].p_pa
        );
    }
    // The contact network holds at every level (it came apart below ~1
    // MPa-real before the background drag of `compress`).
    for c in &r.curve {
        assert!(
            c.coordination > 3.0,
            "coordination {:.2} at {:.3e} Pa: the packing came apart",
            c.coordination,
            c.target_pa
        );
    }
    // At the levels that reached their target and relaxed, the wall and
    // Love–Weber pressures agree (§O).
    for c in r.curve.iter().filter(|c| c.converged) {
        let d = (c.p_love_weber_pa - c.p_pa).abs() / c.p_pa;
        assert!(
            d < 0.05,
            "wall {:.4e} and Love–Weber {:.4e} pressures differ by {d:.3} at a relaxed level",
            c.p_pa,
            c.p_love_weber_pa
        );
    }
    // The sample's mean pressure from its boundary (with the side wall's
    // shear) is the Love–Weber pressure at rest, exactly but for the
    // grains' inertia, while the side wall's friction takes so much of the
    // load that the piston's stress is not the sample's vertical stress.
    for c in r.curve.iter().filter(|c| c.quasi_static) {
        let d = (c.p_love_weber_pa - c.p_pa).abs() / c.p_pa;
        println!(
            "boundary {:.5e} LW {:.5e} ({d:.1e}); piston {:.4e} sigma_v {:.4e} side shear {:.3e} Pa",
            c.p_pa, c.p_love_weber_pa, c.sigma_piston_pa, c.sigma_v_pa, c.side_shear_pa
        );
        assert!(
            d < 2e-3,
            "boundary {:.5e} and Love–Weber {:.5e} pressures differ by {d:.1e} at a record at rest",
            c.p_pa,
            c.p_love_weber_pa
        );
        assert!(
            c.sigma_piston_pa > 1.1 * c.sigma_v_pa && c.side_shear_pa > 0.0,
            "the side wall carries no load: piston {:.4e}, sigma_v {:.4e}, shear {:.3e} Pa",
            c.sigma_piston_pa,
            c.sigma_v_pa,
            c.side_shear_pa
        );
    }
    // Two thirds of the levels at least are quasi-static records (the fit's
    // points); this fixture gives a level only 0.04 s (no inertial-time
    // budget), which the loose packing's lowest levels may not come to rest in.
    let qs = r.curve.iter().filter(|c| c.quasi_static).count();
    assert!(
        qs * 3 >= r.curve.len() * 2,
        "only {qs} of {} levels are quasi-static",
        r.curve.len()
    );
    let f = r.fit.as_ref().expect("a fit");
    assert!(f.converged, "the Bauer fit did not converge: {}", r.fit_message);
    println!(
        "fit: e0 {:.4} h_s {:.4e} Pa n {:.4} rmse {:.2e}",
        f.e0, f.h_s_pa, f.n, f.rmse
    );
    let summary = serde_json::json!({
        "particles": r.particles,
        "levels": r.curve.len(),
        "quasi_static_levels": qs,
        "e_first": sig(r.curve[0].e, 3),
        "e_last": sig(r.curve.last().unwrap().e, 3),
        "e0": sig(f.e0, 3),
        "h_s_pa": sig(f.h_s_pa, 2),
        "n": sig(f.n, 2),
    });
    insta::assert_snapshot!(
        "small_compression_summary",
        serde_json::to_string_pretty(&summary).unwrap()
    );
    // Virgin loading (§E6): the sample was poured at the compression's
    // gravity, so its own weight is under a tenth of the first level.
    assert!(
        r.preparation_stress_pa <= 0.1 * r.curve[0].target_pa,
        "preparation stress {:.3e} Pa against a first level of {:.3e} Pa",
        r.preparation_stress_pa,
        r.curve[0].target_pa
    );

    // A record at rest drifted over its window by at most `drift_fraction`
    // of the step in e to the next recorded level, measured on the curve
    // itself: a level held again from its record (`retakes`) must leave no
    // trace of the approach it replaced.
    for (k, w) in r.curve.windows(2).enumerate() {
        let step = (w[0].e - w[1].e).abs();
        assert_eq!(w[0].e_step, step, "level {k}: the step judged is not the curve's");
        if w[0].quasi_static {
            assert!(
                w[0].e_drift.abs() <= exp.compression.drift_fraction * step,
                "level {k} at rest with a drift of {:.2e} against a step of {step:.2e}",
                w[0].e_drift
            );
        }
    }

    // The same sample recorded too early: each level gets a millisecond and
    // a window of half an inertial time. Most records are then caught
    // moving, and a record the criteria let through is where the sample,
    // given its full time, came to rest (within a quarter of the level's
    // step in e).
    let mut early = exp.clone();
    early.compression.max_time_per_level = 1e-3;
    early.compression.level_inertial_times = None;
    early.compression.level_time_bound = 1.0;
    early.compression.record_window_inertial_times = 0.5;
    let hurried = run_point(&early, &base).unwrap();
    let flagged = hurried.curve.iter().filter(|c| !c.quasi_static).count();
    for (c, rested) in hurried.curve.iter().zip(&r.curve) {
        println!(
            "early: target {:.3e} e {:.5} (at rest: {:.5}) quasi-static {} fails `{}`",
            c.target_pa, c.e, rested.e, c.quasi_static, c.not_at_rest
        );
        if c.quasi_static && rested.quasi_static {
            assert!(
                (c.e - rested.e).abs() <= 0.25 * rested.e_step,
                "a record taken early passed as at rest at {:.3e} Pa with e = {:.5}, but at rest e = {:.5} (step {:.2e})",
                c.target_pa,
                c.e,
                rested.e,
                rested.e_step
            );
        }
    }
    assert!(
        flagged * 2 >= hurried.curve.len(),
        "only {flagged} of {} records taken too early were flagged",
        hurried.curve.len()
    );
}

//! reference/compression: the LIGGGHTS servo-piston compression of 555 grains. Not yet compared (granudem's
//! stress-controlled piston lives in `calibrate::oedometer`, whose low-pressure end is still being fixed; see the
//! scene README). This checks that the pour stage `scene.json` reproduces the peer's initial packing exactly.

#[test]
fn pour_scene_is_the_peers_packing() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/compression/scene.json");
    let built = granudem::scene::Scene::load(&path).unwrap().build().unwrap();
    let p = &built.world.particles;
    assert_eq!(p.len(), 555);
    // V_solid of reference/compression/README.md.
    let v = p.solid_volume();
    assert!(
        (v / 2.465228138e-6 - 1.0).abs() < 1e-9,
        "solid volume {v:.9e} m^3 vs the peer's 2.465228138e-6 m^3"
    );
    let granudem::contact::ContactLaw::HertzHistory(law) = built.world.law else {
        panic!("the compression scene uses hertz_history")
    };
    assert_eq!(
        (law.mu, law.mu_wall),
        (0.5, 0.0),
        "mu = 0.5 between grains, 0 on the walls"
    );
}

//! Settling of 4893 spheres in a cylinder (reference/settle_cylinder). CI: granudem's observables on the stored
//! final LIGGGHTS packing (seed 1) against the values of the peer's post-processing (same positions: exact contact
//! counts and heights, φ_interior to the quasi-Monte Carlo error). Full runs of granudem from the peers' initial
//! positions, compared as distributions (difference of means over the pooled seed-to-seed std, tolerance 3):
//! `cargo test --release --test reference_settle_cylinder -- --ignored --nocapture` (minutes per seed).

fn check(rows: &[granudem::reference::ComparisonRow]) {
    for r in rows {
        assert!(
            r.pass,
            "{} {} vs {}: granudem {:.6e}, peer {:.6e}, difference ({}) {:.3e} beyond tolerance {:.1e}",
            r.scene, r.quantity, r.peer, r.granudem, r.peer_value, r.metric, r.difference, r.tolerance
        );
    }
}

#[test]
fn reference_settle_cylinder_packing() {
    let rows = granudem::reference::settle_cylinder_packing().expect("comparison runs");
    let table = granudem::reference::table(&rows);
    println!("{table}");
    check(&rows);
    insta::assert_snapshot!("reference_settle_cylinder_packing", table);
}

#[test]
#[ignore = "minutes: full settle runs of 3 seeds, 60000 steps each"]
fn reference_settle_cylinder_runs() {
    // GRANUDEM_SETTLE_SEEDS=1 runs one seed (then the pooled std is the peer's alone).
    let seeds: Vec<u32> = std::env::var("GRANUDEM_SETTLE_SEEDS")
        .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|_| vec![1, 2, 3]);
    let started = std::time::Instant::now();
    let rows = granudem::reference::settle_cylinder_runs(&seeds, 60_000).expect("settle runs");
    println!("{} seed(s) in {:.1} s", seeds.len(), started.elapsed().as_secs_f64());
    println!("{}", granudem::reference::table(&rows));
    check(&rows);
}

/// `reference/settle_cylinder/scene.json` (granudem's own jitter of the peers' lattice) builds the peers' N = 4893.
#[test]
fn scene_json_builds_the_peers_lattice() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reference/settle_cylinder/scene.json");
    let built = granudem::scene::Scene::load(&path).unwrap().build().unwrap();
    let p = &built.world.particles;
    assert_eq!(p.len(), 4893, "the peers' lattice has 4893 sites");
    let top = p.position.iter().map(|x| x.z).fold(f64::MIN, f64::max);
    assert!((top - 0.043).abs() < 1e-9, "top layer at 43 mm, got {top}");
}

//! Restitution e(v0) of the paper's law with γn = η0 √R* against LAMMPS `damping viscoelastic`
//! (reference/viscoelastic_sweep, SPEC §M10): |Δe| ≤ 1e-6 for every row of restitution.csv.

#[test]
fn reference_viscoelastic_sweep() {
    let rows = granudem::reference::viscoelastic_sweep(false).expect("comparison runs");
    let table = granudem::reference::table(&rows);
    println!("{table}");
    for r in &rows {
        assert!(
            r.pass,
            "{} {} vs {}: granudem {:.6e}, peer {:.6e}, difference ({}) {:.3e} beyond tolerance {:.1e}",
            r.scene, r.quantity, r.peer, r.granudem, r.peer_value, r.metric, r.difference, r.tolerance
        );
    }
    insta::assert_snapshot!("reference_viscoelastic_sweep", table);
}

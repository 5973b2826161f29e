//! Elastic Hertz impact on a plane: granudem (both laws) against YADE, LIGGGHTS and LAMMPS step by step
//! (reference/hertz_impact). Metrics: max deviation of z(t), F(t), v(t) over the peak; relative error of
//! h_max and t_c; absolute error of e; tolerances in `granudem::reference::hertz_impact`.

#[test]
fn reference_hertz_impact() {
    let rows = granudem::reference::hertz_impact().expect("comparison runs");
    let table = granudem::reference::table(&rows);
    println!("{table}");
    for r in &rows {
        assert!(
            r.pass,
            "{} {} vs {}: granudem {:.6e}, peer {:.6e}, difference ({}) {:.3e} beyond tolerance {:.1e}",
            r.scene, r.quantity, r.peer, r.granudem, r.peer_value, r.metric, r.difference, r.tolerance
        );
    }
    insta::assert_snapshot!("reference_hertz_impact", table);
}

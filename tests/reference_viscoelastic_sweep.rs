//! Restitution e(v0) of the paper's law with γn = η0 √R* against LAMMPS `damping viscoelastic`
//! (reference/viscoelastic_sweep, SPEC §M10): |Δe| ≤ 1e-6 for every row of restitution.csv.

mod common;

#[test]
fn reference_viscoelastic_sweep() {
    let rows = granudem::reference::viscoelastic_sweep(false).expect("comparison runs");
    let table = common::check_comparisons(&rows);
    insta::assert_snapshot!("reference_viscoelastic_sweep", table);
}

//! Elastic Hertz impact on a plane: granudem (both laws) against YADE, LIGGGHTS and LAMMPS step by step
//! (reference/hertz_impact). Metrics: max deviation of z(t), F(t), v(t) over the peak; relative error of
//! h_max and t_c; absolute error of e; tolerances in `granudem::reference::hertz_impact`.

mod common;

#[test]
fn reference_hertz_impact() {
    let rows = granudem::reference::hertz_impact().expect("comparison runs");
    let table = common::check_comparisons(&rows);
    insta::assert_snapshot!("reference_hertz_impact", table);
}

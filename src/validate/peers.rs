//! Family `reference`: granudem against the stored outputs of YADE,
//! LIGGGHTS and LAMMPS (§R), from [`crate::reference::comparisons`]; each
//! row's metric is named in its quantity.

use super::Row;

pub fn rows(quick: bool) -> Vec<Row> {
    match crate::reference::comparisons(quick) {
        Ok(list) => list
            .into_iter()
            .map(|c| {
                Row::new(
                    format!("reference/{},{}", c.scene, c.peer),
                    format!("{} [{}]", c.quantity, c.metric),
                    c.granudem,
                    c.peer_value,
                    c.difference.abs(),
                    c.tolerance,
                )
            })
            .collect(),
        Err(e) => vec![Row::new(
            "reference/all",
            format!("comparisons could not run: {e}"),
            f64::NAN,
            f64::NAN,
            f64::NAN,
            0.0,
        )],
    }
}

//! `granudem bench [--quick]`: benchmarks of §P.
//!
//! - [`accuracy_cost`] (§P2): error against wall time for Verlet and PEFRL
//!   on the closed-form scenes → `accuracy_cost.csv`, `accuracy_cost.svg`,
//!   `accuracy_cost_orders.csv` (measured convergence orders and each
//!   scene's cheapest dt fraction meeting its tolerance).
//! - [`throughput`] (§P1, §P3, §P4): particle-steps/s on the settle-cylinder
//!   scene against LIGGGHTS and LAMMPS run on the same N and steps in the
//!   same session (stored peer figures, labelled `stored`, when they are not
//!   installed), 2-thread speed-up, scaling in N, peak RSS, and the §P3
//!   variants → `throughput.csv` (peer decks and logs under `peers/`).

pub mod accuracy_cost;
pub mod python_random;
pub mod throughput;

use std::path::Path;

/// `granudem bench`: writes the benchmark outputs under `out`.
pub fn command(quick: bool, out: &Path, quiet: bool) -> crate::Result<()> {
    crate::output_dir::check_output_dir(out)?;
    let t = std::time::Instant::now();
    let records = accuracy_cost::measure(quick, |line| {
        if !quiet {
            eprintln!("bench: {line}");
        }
    })?;
    let orders = accuracy_cost::orders(&records);
    crate::output_dir::prepare_output_dir(out, quiet)?;
    crate::output_dir::write_atomic(&out.join("accuracy_cost.csv"), accuracy_cost::csv(&records).as_bytes())?;
    crate::output_dir::write_atomic(
        &out.join("accuracy_cost_orders.csv"),
        accuracy_cost::orders_csv(&orders).as_bytes(),
    )?;
    crate::output_dir::write_atomic(
        &out.join("accuracy_cost.svg"),
        accuracy_cost::figure(&records)?.as_bytes(),
    )?;
    // Throughput benchmark (§P1).
    // throughput.csv is rewritten after each block of rows (the last write
    // is the whole table): a failure late in the run keeps what was
    // measured before it.
    let csv_path = out.join("throughput.csv");
    let rows = throughput::measure(
        quick,
        &out.join("peers"),
        |line| {
            if !quiet {
                eprintln!("bench: {line}");
            }
        },
        |rows| crate::output_dir::write_atomic(&csv_path, throughput::csv(rows).as_bytes()),
    )?;
    if !quiet {
        println!("{}", throughput::table(&rows));
        if let Some(b) = throughput::scaling_exponent(&rows) {
            println!("wall time per step ∝ N^{b:.3} (settle_cylinder/tall, scaling rows)");
        }
        println!("(* = stored peer figure, reference/settle_cylinder/throughput.csv)");
        println!("wrote throughput.csv in {}", out.display());
    }
    if !quiet {
        println!("{}", accuracy_cost::table(&orders));
        println!(
            "wrote accuracy_cost.csv, accuracy_cost_orders.csv and accuracy_cost.svg in {} ({:.1} s)",
            out.display(),
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

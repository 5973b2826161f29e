//! `granudem bench [--quick]`: benchmarks of §P.
//!
//! - [`accuracy_cost`] (§P2): error against wall time for Verlet and PEFRL
//!   on the closed-form scenes → `accuracy_cost.csv`, `accuracy_cost.svg`,
//!   `accuracy_cost_orders.csv` (measured convergence orders and each
//!   scene's cheapest dt fraction meeting its tolerance).
//! - Throughput (§P1, `throughput.csv`: scene, N, threads, steps,
//!   particle-steps/s, peak RSS) is not part of this module yet: it is to be
//!   added as `pub mod throughput;` next to `accuracy_cost` and called from
//!   [`command`] after it (see the marked place below).

pub mod accuracy_cost;
pub mod python_random;
pub mod throughput;

use std::path::Path;

/// `granudem bench`: writes the benchmark outputs under `out`.
pub fn command(quick: bool, out: &Path, quiet: bool) -> crate::Result<()> {
    crate::run::check_output_dir(out)?;
    let t = std::time::Instant::now();
    let records = accuracy_cost::measure(quick, |line| {
        if !quiet {
            eprintln!("bench: {line}");
        }
    })?;
    let orders = accuracy_cost::orders(&records);
    crate::run::prepare_output_dir(out, quiet)?;
    crate::run::write_atomic(&out.join("accuracy_cost.csv"), accuracy_cost::csv(&records).as_bytes())?;
    crate::run::write_atomic(
        &out.join("accuracy_cost_orders.csv"),
        accuracy_cost::orders_csv(&orders).as_bytes(),
    )?;
    crate::run::write_atomic(
        &out.join("accuracy_cost.svg"),
        accuracy_cost::figure(&records)?.as_bytes(),
    )?;
    // Throughput benchmark (§P1): add its call here, writing throughput.csv.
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

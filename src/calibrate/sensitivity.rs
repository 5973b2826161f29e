//! Sensitivity tables (§E9), built with polars: for each output (e0, h_s,
//! n, RMSE, billiard errors) against each swept input (γn, μk, μs, tanθr),
//! the elasticity d ln y/d ln x at the base point (one-at-a-time designs:
//! from the extreme levels around the base) with the replicate spread
//! beside it, and Spearman's rank correlation over all design points.

use polars::prelude::*;

use super::experiment::PARAMETERS;
use super::sweep::PointResult;
use crate::error::{Error, Result};

/// The outputs the tables cover.
/// e at 100 kPa and λ = −de/d ln p at 100 kPa and 1 MPa are what a curve
/// identifies well; h_s and n move together along the fit's ridge.
pub const OUTPUTS: [&str; 9] = [
    "e0",
    "h_s_pa",
    "n",
    "e_100kpa",
    "lambda_100kpa",
    "lambda_1mpa",
    "rmse",
    "billiard_t1_err",
    "billiard_t_rest_err",
];

fn output(r: &PointResult, k: usize) -> f64 {
    let f = r.fit.as_ref().filter(|f| f.converged);
    match k {
        0 => f.map_or(f64::NAN, |f| f.e0),
        1 => f.map_or(f64::NAN, |f| f.h_s_pa),
        2 => f.map_or(f64::NAN, |f| f.n),
        3 => f.map_or(f64::NAN, |f| f.e_100kpa.value),
        4 => f.map_or(f64::NAN, |f| f.lambda_100kpa.value),
        5 => f.map_or(f64::NAN, |f| f.lambda_1mpa.value),
        6 => f.map_or(f64::NAN, |f| f.rmse),
        7 => r.billiard.map_or(f64::NAN, |b| b.t1_rel_error),
        _ => r.billiard.and_then(|b| b.t_rest_rel_error).unwrap_or(f64::NAN),
    }
}

fn pl(e: PolarsError) -> Error {
    Error::Failed(format!("polars: {e}"))
}

/// One point per row: design key, inputs, seed, outputs.
pub fn points_frame(results: &[PointResult]) -> Result<DataFrame> {
    let design: Vec<String> = results
        .iter()
        .map(|r| r.id.split('-').next().unwrap_or("").to_string())
        .collect();
    let mut columns: Vec<Column> = vec![Column::new("design".into(), design)];
    for (k, name) in PARAMETERS.iter().enumerate() {
        columns.push(Column::new(
            (*name).into(),
            results.iter().map(|r| r.values[k]).collect::<Vec<f64>>(),
        ));
    }
    columns.push(Column::new(
        "seed".into(),
        results.iter().map(|r| r.seed).collect::<Vec<u64>>(),
    ));
    columns.push(Column::new(
        "base".into(),
        results.iter().map(|r| r.base).collect::<Vec<bool>>(),
    ));
    for (k, name) in OUTPUTS.iter().enumerate() {
        let v: Vec<Option<f64>> = results
            .iter()
            .map(|r| Some(output(r, k)).filter(|x| x.is_finite()))
            .collect();
        columns.push(Column::new((*name).into(), v));
    }
    DataFrame::new(columns).map_err(pl)
}

/// Replicate means and spreads of every output per design point: the
/// points frame filtered by design key, each output column aggregated
/// (mean, sample standard deviation) by polars.
pub fn design_frame(points: &DataFrame) -> Result<DataFrame> {
    let keys = points.column("design").map_err(pl)?.str().map_err(pl)?.clone();
    let mut designs: Vec<String> = keys.into_iter().flatten().map(|s| s.to_string()).collect();
    designs.sort();
    designs.dedup();
    let mut inputs: Vec<Vec<f64>> = vec![Vec::new(); PARAMETERS.len()];
    let mut base = Vec::new();
    let mut replicates = Vec::new();
    let mut means: Vec<Vec<Option<f64>>> = vec![Vec::new(); OUTPUTS.len()];
    let mut stds: Vec<Vec<Option<f64>>> = vec![Vec::new(); OUTPUTS.len()];
    for d in &designs {
        let mask = keys.equal(d.as_str());
        let sub = points.filter(&mask).map_err(pl)?;
        for (k, p) in PARAMETERS.iter().enumerate() {
            inputs[k].push(sub.column(p).map_err(pl)?.f64().map_err(pl)?.get(0).unwrap_or(f64::NAN));
        }
        base.push(
            sub.column("base")
                .map_err(pl)?
                .bool()
                .map_err(pl)?
                .get(0)
                .unwrap_or(false),
        );
        replicates.push(sub.height() as u64);
        for (k, o) in OUTPUTS.iter().enumerate() {
            let c = sub.column(o).map_err(pl)?.f64().map_err(pl)?.clone();
            means[k].push(c.mean());
            stds[k].push(c.std(1));
        }
    }
    let mut columns: Vec<Column> = vec![Column::new("design".into(), designs)];
    for (k, p) in PARAMETERS.iter().enumerate() {
        columns.push(Column::new((*p).into(), inputs[k].clone()));
    }
    columns.push(Column::new("base".into(), base));
    columns.push(Column::new("replicates".into(), replicates));
    for (k, o) in OUTPUTS.iter().enumerate() {
        columns.push(Column::new(format!("{o}_mean").into(), means[k].clone()));
        columns.push(Column::new(format!("{o}_std").into(), stds[k].clone()));
    }
    DataFrame::new(columns).map_err(pl)
}

/// One row of the sensitivity table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Sensitivity {
    pub output: String,
    pub input: String,
    /// d ln y / d ln x at the base point (None if the design has no levels around it).
    pub elasticity: Option<f64>,
    /// Its spread from the base replicates (one standard deviation).
    pub elasticity_spread: Option<f64>,
    /// Spearman rank correlation over the design points.
    pub rank_correlation: Option<f64>,
    /// Design points that entered the correlation.
    pub points: usize,
}

fn get(df: &DataFrame, column: &str) -> Result<Vec<Option<f64>>> {
    let c = df.column(column).map_err(pl)?.cast(&DataType::Float64).map_err(pl)?;
    Ok(c.f64().map_err(pl)?.into_iter().collect())
}

fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut k = 0;
    while k < idx.len() {
        let mut j = k;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[k]] {
            j += 1;
        }
        let mean = (k + j) as f64 / 2.0 + 1.0;
        for t in k..=j {
            r[idx[t]] = mean;
        }
        k = j + 1;
    }
    r
}

/// Spearman's ρ (Pearson correlation of the ranks, ties averaged).
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() < 3 {
        return None;
    }
    let (rx, ry) = (ranks(x), ranks(y));
    let n = x.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let cov: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - mx) * (b - my)).sum();
    let vx: f64 = rx.iter().map(|a| (a - mx).powi(2)).sum();
    let vy: f64 = ry.iter().map(|b| (b - my).powi(2)).sum();
    (vx > 0.0 && vy > 0.0).then(|| cov / (vx * vy).sqrt())
}

/// The sensitivity table from the design frame.
pub fn table(design: &DataFrame, base: [f64; 4]) -> Result<Vec<Sensitivity>> {
    let inputs: Vec<Vec<Option<f64>>> = PARAMETERS.iter().map(|p| get(design, p)).collect::<Result<_>>()?;
    let is_base: Vec<bool> = design
        .column("base")
        .map_err(pl)?
        .bool()
        .map_err(pl)?
        .into_iter()
        .map(|b| b.unwrap_or(false))
        .collect();
    let mut rows = Vec::new();
    for o in OUTPUTS {
        let mean = get(design, &format!("{o}_mean"))?;
        let std = get(design, &format!("{o}_std"))?;
        let base_row = is_base.iter().position(|b| *b);
        for (k, name) in PARAMETERS.iter().enumerate() {
            // Points that differ from the base in this input only.
            let along: Vec<usize> = (0..mean.len())
                .filter(|&r| {
                    (0..4).all(|q| {
                        q == k || inputs[q][r].is_some_and(|v| (v - base[q]).abs() <= 1e-12 * base[q].abs().max(1e-300))
                    })
                })
                .filter(|&r| mean[r].is_some() && inputs[k][r].is_some_and(|v| v > 0.0))
                .collect();
            let lo = along
                .iter()
                .min_by(|&&a, &&b| inputs[k][a].unwrap().total_cmp(&inputs[k][b].unwrap()))
                .copied();
            let hi = along
                .iter()
                .max_by(|&&a, &&b| inputs[k][a].unwrap().total_cmp(&inputs[k][b].unwrap()))
                .copied();
            let (elasticity, spread) = match (lo, hi) {
                (Some(a), Some(b)) if a != b && mean[a].unwrap() > 0.0 && mean[b].unwrap() > 0.0 => {
                    let dlx = (inputs[k][b].unwrap() / inputs[k][a].unwrap()).ln();
                    let el = (mean[b].unwrap() / mean[a].unwrap()).ln() / dlx;
                    // Spread: the base point's replicate scatter, relative, for both ends.
                    let sd = base_row
                        .and_then(|r| std[r].zip(mean[r]))
                        .map(|(s, m)| (2.0f64).sqrt() * s / m / dlx.abs());
                    (Some(el), sd)
                }
                _ => (None, None),
            };
            let pairs: Vec<(f64, f64)> = (0..mean.len())
                .filter_map(|r| Some((inputs[k][r]?, mean[r]?)))
                .collect();
            let (xs, ys): (Vec<f64>, Vec<f64>) = pairs.iter().cloned().unzip();
            let distinct = {
                let mut x = xs.clone();
                x.sort_by(f64::total_cmp);
                x.dedup();
                x.len()
            };
            rows.push(Sensitivity {
                output: o.to_string(),
                input: name.to_string(),
                elasticity,
                elasticity_spread: spread,
                rank_correlation: if distinct >= 2 { spearman(&xs, &ys) } else { None },
                points: pairs.len(),
            });
        }
    }
    Ok(rows)
}

/// The table as a polars frame (for CSV).
pub fn table_frame(rows: &[Sensitivity]) -> Result<DataFrame> {
    DataFrame::new(vec![
        Column::new(
            "output".into(),
            rows.iter().map(|r| r.output.clone()).collect::<Vec<_>>(),
        ),
        Column::new("input".into(), rows.iter().map(|r| r.input.clone()).collect::<Vec<_>>()),
        Column::new(
            "elasticity".into(),
            rows.iter().map(|r| r.elasticity).collect::<Vec<_>>(),
        ),
        Column::new(
            "elasticity_spread".into(),
            rows.iter().map(|r| r.elasticity_spread).collect::<Vec<_>>(),
        ),
        Column::new(
            "rank_correlation".into(),
            rows.iter().map(|r| r.rank_correlation).collect::<Vec<_>>(),
        ),
        Column::new(
            "points".into(),
            rows.iter().map(|r| r.points as u64).collect::<Vec<_>>(),
        ),
    ])
    .map_err(pl)
}

/// Writes a frame as CSV (atomically).
pub fn write_csv(df: &mut DataFrame, path: &std::path::Path) -> Result<()> {
    let mut buf = Vec::new();
    CsvWriter::new(&mut buf).finish(df).map_err(pl)?;
    crate::output_dir::write_atomic(path, &buf)
}

/// The table as Markdown, with the spread beside each elasticity.
pub fn markdown(rows: &[Sensitivity]) -> String {
    let f = |x: Option<f64>| x.map(|v| format!("{v:+.3}")).unwrap_or_else(|| "–".into());
    let mut s = String::from("| output | input | elasticity d ln y/d ln x | ± replicate spread | rank correlation | points |\n|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            r.output,
            r.input,
            f(r.elasticity),
            r.elasticity_spread
                .map(|v| format!("{v:.3}"))
                .unwrap_or_else(|| "–".into()),
            f(r.rank_correlation),
            r.points
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spearman_of_monotone_data_is_one() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let y = [1.0, 8.0, 27.0, 64.0];
        assert!((spearman(&x, &y).unwrap() - 1.0).abs() < 1e-12);
        let yr: Vec<f64> = y.iter().rev().cloned().collect();
        assert!((spearman(&x, &yr).unwrap() + 1.0).abs() < 1e-12);
    }
}

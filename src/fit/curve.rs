//! A compression curve (p, e) checked once for every fitter, and its CSV reader.

use std::path::Path;

use crate::{Error, Result};

/// Where the values of a curve came from, so that errors name what the user
/// wrote: `curve.e[3]` for slices, `curve.csv line 5 column e` for a file.
pub(crate) enum Source<'a> {
    /// Two slices handed to [`crate::fit::fit_bauer`] and friends.
    Slices,
    /// A CSV file: its name and the 1-based line of each data row.
    Csv { file: &'a str, lines: &'a [usize] },
}

impl Source<'_> {
    /// The name of one value, `column` being `p_pa` or `e`.
    pub(crate) fn cell(&self, column: &str, index: usize) -> String {
        match self {
            Source::Slices => format!("curve.{column}[{index}]"),
            Source::Csv { file, lines } => match lines.get(index) {
                Some(line) => format!("{file} line {line} column {column}"),
                None => format!("{file} column {column}"),
            },
        }
    }

    /// The name of a whole column.
    pub(crate) fn column(&self, column: &str) -> String {
        match self {
            Source::Slices => format!("curve.{column}"),
            Source::Csv { file, .. } => format!("{file} column {column}"),
        }
    }

    /// The name of the curve as a whole.
    pub(crate) fn whole(&self) -> String {
        match self {
            Source::Slices => "curve".to_string(),
            Source::Csv { file, .. } => file.to_string(),
        }
    }
}

/// A curve that passed [`Curve::checked`]: finite p > 0 and e > 0, at least
/// [`MIN_POINTS`](crate::fit::MIN_POINTS) points and 3 distinct pressures, e not
/// all equal and decreasing with ln p overall. Sorted by increasing p (stable).
#[derive(Debug, Clone)]
pub(crate) struct Curve {
    /// Mean pressure p in Pa, increasing.
    pub p_pa: Vec<f64>,
    /// Void ratio e at each pressure.
    pub e: Vec<f64>,
}

impl Curve {
    /// Checks a curve for a Bauer fit; the error names the field and value.
    pub(crate) fn checked(p_pa: &[f64], e: &[f64], source: &Source) -> Result<Curve> {
        if p_pa.len() != e.len() {
            return Err(Error::input(
                source.column("e"),
                format!("{} values", e.len()),
                format!(
                    "{} has {} values; give one void ratio per pressure",
                    source.column("p_pa"),
                    p_pa.len()
                ),
            ));
        }
        let min_points = crate::fit::MIN_POINTS;
        if p_pa.len() < min_points {
            return Err(Error::input(
                source.whole(),
                format!("{} points", p_pa.len()),
                format!(
                    "a Bauer fit needs at least {min_points} points (3 parameters and one degree of \
                     freedom for the intervals); use 12 or more log-spaced points from 10 kPa to 10 MPa"
                ),
            ));
        }
        for (i, &p) in p_pa.iter().enumerate() {
            if !(p.is_finite() && p > 0.0) {
                return Err(Error::input(
                    source.cell("p_pa", i),
                    p,
                    "the mean pressure must be finite and > 0 in Pa (compression positive)",
                ));
            }
        }
        for (i, &ei) in e.iter().enumerate() {
            if !(ei.is_finite() && ei > 0.0) {
                return Err(Error::input(
                    source.cell("e", i),
                    ei,
                    "the void ratio must be finite and > 0",
                ));
            }
        }

        let mut order: Vec<usize> = (0..p_pa.len()).collect();
        order.sort_by(|&a, &b| p_pa[a].total_cmp(&p_pa[b]));
        let p_sorted: Vec<f64> = order.iter().map(|&i| p_pa[i]).collect();
        let e_sorted: Vec<f64> = order.iter().map(|&i| e[i]).collect();

        let distinct = 1 + p_sorted.windows(2).filter(|w| w[1] > w[0]).count();
        if distinct < 3 {
            return Err(Error::input(
                source.column("p_pa"),
                format!("{distinct} distinct pressure(s)"),
                "a Bauer fit needs at least 3 distinct pressures, ideally log-spaced over 3 decades",
            ));
        }
        if e_sorted.iter().all(|&ei| ei == e_sorted[0]) {
            return Err(Error::input(
                source.column("e"),
                format!("all {}", e_sorted[0]),
                "flat curve: e does not change with p, so h_s and n cannot be identified",
            ));
        }
        let slope = slope_against_ln_p(&p_sorted, &e_sorted);
        if slope.is_nan() || slope >= 0.0 {
            return Err(Error::input(
                source.column("e"),
                format!("slope de/d(ln p) = {slope:+.3e}"),
                "e must decrease as p increases (compression curve, p in Pa compression positive); \
                 check the column order and the sign of p",
            ));
        }
        Ok(Curve {
            p_pa: p_sorted,
            e: e_sorted,
        })
    }
}

/// Least-squares slope of e against ln p.
fn slope_against_ln_p(p_pa: &[f64], e: &[f64]) -> f64 {
    let n = p_pa.len() as f64;
    let x: Vec<f64> = p_pa.iter().map(|p| p.ln()).collect();
    let x_mean = x.iter().sum::<f64>() / n;
    let e_mean = e.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(e).map(|(x, e)| (x - x_mean) * (e - e_mean)).sum();
    let sxx: f64 = x.iter().map(|x| (x - x_mean).powi(2)).sum();
    sxy / sxx
}

/// A curve as read from a CSV file, before any physical check.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvCurve {
    /// Column `p_pa`: mean pressure in Pa.
    pub p_pa: Vec<f64>,
    /// Column `e`: void ratio.
    pub e: Vec<f64>,
    /// Optional column `e_sd`: the standard deviation of each e.
    pub e_sd: Option<Vec<f64>>,
    /// 1-based line number of each data row in the file.
    pub lines: Vec<usize>,
    /// The file name used in error messages (e.g. `curve.csv`).
    pub file: String,
}

impl CsvCurve {
    pub(crate) fn source(&self) -> Source<'_> {
        Source::Csv {
            file: &self.file,
            lines: &self.lines,
        }
    }
}

/// Reads a CSV file whose header names columns `p_pa` (mean pressure, Pa) and
/// `e` (void ratio), and optionally `e_sd` (its standard deviation), in any
/// order; other columns are ignored, blank lines
/// skipped. Errors name the file, line and column of the bad cell.
pub fn read_curve_csv(path: &Path) -> Result<CsvCurve> {
    let text = std::fs::read_to_string(path).map_err(|err| Error::unreadable("CURVE", path, err))?;
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    parse_curve_csv(&text, &file)
}

/// [`read_curve_csv`] on text already in memory; `file` names it in errors.
pub(crate) fn parse_curve_csv(text: &str, file: &str) -> Result<CsvCurve> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, line)| (i + 1, line))
        .filter(|(_, line)| !line.trim().is_empty());

    let Some((_, header)) = rows.next() else {
        return Err(Error::input(
            file,
            "(empty file)",
            "expected a header line naming columns `p_pa` and `e`",
        ));
    };
    let names: Vec<&str> = header.split(',').map(unquote).collect();
    let column = |name: &str| {
        names.iter().position(|n| *n == name).ok_or_else(|| {
            Error::input(
                format!("{file} column {name}"),
                format!("header `{}`", header.trim()),
                format!(
                    "missing column `{name}`; the header must name `p_pa` (mean pressure, Pa) \
                     and `e` (void ratio)"
                ),
            )
        })
    };
    let p_col = column("p_pa")?;
    let e_col = column("e")?;
    let sd_col = names.iter().position(|n| *n == "e_sd");

    let mut curve = CsvCurve {
        p_pa: Vec::new(),
        e: Vec::new(),
        e_sd: sd_col.map(|_| Vec::new()),
        lines: Vec::new(),
        file: file.to_string(),
    };
    for (line_no, line) in rows {
        let cells: Vec<&str> = line.split(',').map(unquote).collect();
        let cell = |col: usize, name: &str| -> Result<f64> {
            let field = format!("{file} line {line_no} column {name}");
            match cells.get(col) {
                None => Err(Error::input(
                    field,
                    "(missing)",
                    format!("line has {} cells, the header {}", cells.len(), names.len()),
                )),
                Some(raw) => raw
                    .parse::<f64>()
                    .map_err(|_| Error::input(field, format!("`{raw}`"), "not a number")),
            }
        };
        curve.p_pa.push(cell(p_col, "p_pa")?);
        curve.e.push(cell(e_col, "e")?);
        if let (Some(col), Some(sd)) = (sd_col, curve.e_sd.as_mut()) {
            sd.push(cell(col, "e_sd")?);
        }
        curve.lines.push(line_no);
    }
    Ok(curve)
}

fn unquote(cell: &str) -> &str {
    let cell = cell.trim();
    cell.strip_prefix('"')
        .and_then(|c| c.strip_suffix('"'))
        .unwrap_or(cell)
        .trim()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(err: Error) -> String {
        match err {
            Error::Input { field, .. } => field,
            other => panic!("expected Error::Input, got {other:?}"),
        }
    }

    #[test]
    fn sorts_by_pressure_and_keeps_pairs() {
        let c = Curve::checked(&[3.0, 1.0, 4.0, 2.0], &[0.7, 0.9, 0.6, 0.8], &Source::Slices).unwrap();
        assert_eq!(c.p_pa, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(c.e, vec![0.9, 0.8, 0.7, 0.6]);
    }

    #[test]
    fn errors_name_the_cell() {
        let p = [1.0, 2.0, -3.0, 4.0];
        let e = [0.9, 0.8, 0.7, 0.6];
        assert_eq!(
            field_of(Curve::checked(&p, &e, &Source::Slices).unwrap_err()),
            "curve.p_pa[2]"
        );
        let p = [1.0, 2.0, 3.0, 4.0];
        let e = [0.9, 0.8, 0.7, f64::NAN];
        assert_eq!(
            field_of(Curve::checked(&p, &e, &Source::Slices).unwrap_err()),
            "curve.e[3]"
        );
        let lines = [2, 3, 5, 6];
        let src = Source::Csv {
            file: "curve.csv",
            lines: &lines,
        };
        assert_eq!(
            field_of(Curve::checked(&p, &e, &src).unwrap_err()),
            "curve.csv line 6 column e"
        );
    }

    #[test]
    fn csv_reader_finds_columns_and_names_bad_cells() {
        let text = "step, e ,p_pa\n1,0.9,1e4\n\n2,0.8,1e5\r\n3,\"0.7\",1e6\n";
        let c = parse_curve_csv(text, "curve.csv").unwrap();
        assert_eq!(c.p_pa, vec![1e4, 1e5, 1e6]);
        assert_eq!(c.e, vec![0.9, 0.8, 0.7]);
        assert_eq!(c.lines, vec![2, 4, 5]);

        let err = parse_curve_csv("p_pa,e\n1e4,0.9\n1e5,abc\n", "curve.csv").unwrap_err();
        match err {
            Error::Input { field, value, .. } => {
                assert_eq!(field, "curve.csv line 3 column e");
                assert_eq!(value, "`abc`");
            }
            other => panic!("{other:?}"),
        }
        let err = parse_curve_csv("p,e\n1e4,0.9\n", "curve.csv").unwrap_err();
        assert_eq!(field_of(err), "curve.csv column p_pa");
        let err = parse_curve_csv("p_pa,e\n1e4\n", "curve.csv").unwrap_err();
        assert_eq!(field_of(err), "curve.csv line 2 column e");
    }
}

//! Printing and output helpers shared by the examples (not an example itself).
//!
//! Each example includes this file with `#[path = "support/mod.rs"] mod support;`,
//! so the examples stay self-contained and `tests/cli/examples.rs` can include them.

#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};
use std::path::PathBuf;

/// A number with 4 significant digits, right-aligned in a column of width 11.
pub fn num(v: f64) -> String {
    if v == 0.0 {
        return format!("{:>11}", "0");
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:>11.decimals$}")
    } else {
        format!("{v:>11.3e}")
    }
}

/// A matrix, one row per line, entries below `1e-9 · max|m|` (rounding) printed as 0.
pub fn matrix(name: &str, m: &DMatrix<f64>) -> String {
    let tiny = 1e-9 * m.amax();
    let mut out = format!("{name} ({} × {}):\n", m.nrows(), m.ncols());
    for r in 0..m.nrows() {
        out.push_str("   ");
        for c in 0..m.ncols() {
            let v = m[(r, c)];
            out.push_str(&num(if v.abs() <= tiny { 0.0 } else { v }));
        }
        out.push('\n');
    }
    out
}

/// A vector on one line.
pub fn vector(name: &str, v: &DVector<f64>) -> String {
    let body: Vec<String> = v.iter().map(|x| num(*x).trim().to_string()).collect();
    format!("{name} = [{}]\n", body.join(", "))
}

/// A slice on one line.
pub fn list(name: &str, v: &[f64]) -> String {
    vector(name, &DVector::from_column_slice(v))
}

/// Where an example writes its figure: the first command-line argument, else
/// `target/figures/NAME.png` in the crate.
pub fn figure_path(name: &str) -> PathBuf {
    match std::env::args().nth(1) {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("target/figures")
            .join(format!("{name}.png")),
    }
}

/// Renders `figure` to `path` (SVG or PNG by the extension), creating the directory.
pub fn write_figure(figure: &graspkit::plot::Figure, path: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context;
    let format = graspkit::plot::ImageFormat::from_path(path)?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let bytes = figure.render(format)?;
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Where an example that writes several figures writes figure `name`: in the
/// directory given as the first command-line argument, else `target/figures`.
pub fn figure_in_dir(name: &str) -> PathBuf {
    let dir = match std::env::args().nth(1) {
        Some(p) => PathBuf::from(p),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/figures"),
    };
    dir.join(format!("{name}.png"))
}

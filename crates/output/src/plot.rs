//! The plots of a plan: error against height (predicted and, where
//! measured, exact, with the tolerance: the paper's figures 10 and 12)
//! above the layer thickness against height.

use std::path::{Path, PathBuf};

use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use trusurf_slicer::Plan;

/// Width and height of a plot (pixels; SVG user units).
pub const PLOT_SIZE: (u32, u32) = (1000, 800);
/// The error axis reaches at most this many times the tolerance; errors
/// beyond are drawn on the top edge, marked as off the scale.
pub const ERROR_AXIS_CAP: f64 = 10.0;

/// The error axis reaches this many times the largest error plotted, so
/// the legend (upper right) stays clear of the points.
pub const LEGEND_HEADROOM: f64 = 1.45;

/// The embedded font (DejaVu Sans, its licence beside it in `fonts/`).
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
/// The family name the plots use for the embedded font.
const FAMILY: &str = "sans-serif";

/// What can go wrong writing a plot.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file name says neither SVG nor PNG.
    #[error("{0}: a plot is written as .svg or .png")]
    Format(PathBuf),
    /// The plan has no layers.
    #[error("nothing to plot: the plan has no layers")]
    Empty,
    /// Drawing or writing failed.
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font, compiled in.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Writes the plots of `plan` (tolerance `tolerance` mm, titled `title`)
/// to `path`, as SVG or PNG by its extension; written to a temporary file
/// beside it and renamed, so that no half-written plot is left.
pub fn plot_plan(plan: &Plan, tolerance: f64, title: &str, path: &Path) -> Result<(), PlotError> {
    if plan.layers.is_empty() {
        return Err(PlotError::Empty);
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let fail = |e: &dyn std::fmt::Display| PlotError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    match ext.as_deref() {
        Some("svg") => {
            let text = plot_svg(plan, tolerance, title)?;
            crate::files::write_atomic(path, text.as_bytes()).map_err(|e| fail(&e))
        }
        Some("png") => {
            register_font();
            let tmp = crate::files::temporary_for(path);
            let drawn = (|| {
                let root = BitMapBackend::new(&tmp, PLOT_SIZE).into_drawing_area();
                draw(&root, plan, tolerance, title).map_err(|e| fail(&e))?;
                root.present().map_err(|e| fail(&e))
            })();
            drawn
                .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| fail(&e)))
                .inspect_err(|_| {
                    let _ = std::fs::remove_file(&tmp);
                })
        }
        _ => Err(PlotError::Format(path.to_path_buf())),
    }
}

/// The plots of `plan` as SVG text.
pub fn plot_svg(plan: &Plan, tolerance: f64, title: &str) -> Result<String, PlotError> {
    if plan.layers.is_empty() {
        return Err(PlotError::Empty);
    }
    register_font();
    let fail = |e: &dyn std::fmt::Display| PlotError::Write {
        path: PathBuf::from("(svg)"),
        message: e.to_string(),
    };
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, PLOT_SIZE).into_drawing_area();
        draw(&root, plan, tolerance, title).map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(text)
}

/// The two panels: error against height above thickness against height.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plan: &Plan,
    tol: f64,
    title: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let root = root.titled(title, (FAMILY, 26))?;
    let (top, bottom) = root.split_vertically(PLOT_SIZE.1 as i32 * 58 / 100);
    let layers = &plan.layers;
    let z0 = layers.first().map_or(0.0, |l| l.z_bottom);
    let z1 = layers
        .last()
        .map_or(1.0, |l| l.z_top)
        .max(z0 + f64::MIN_POSITIVE);
    let mid = |l: &trusurf_slicer::Layer| 0.5 * (l.z_bottom + l.z_top);
    let predicted: Vec<(f64, f64)> = layers
        .iter()
        .filter_map(|l| l.predicted_error.map(|e| (mid(l), e)))
        .collect();
    let exact: Vec<(f64, f64)> = layers
        .iter()
        .filter_map(|l| l.actual_error.map(|e| (mid(l), e)))
        .collect();
    let largest = predicted
        .iter()
        .chain(&exact)
        .map(|p| p.1)
        .fold(tol, f64::max);
    let cap = ERROR_AXIS_CAP * tol;
    // Headroom above the largest error for the legend.
    let ymax = (LEGEND_HEADROOM * largest)
        .min(cap)
        .max(LEGEND_HEADROOM * tol);
    let clip = |(z, e): (f64, f64)| (z, e.min(ymax));

    // Error against height.
    let mut chart = ChartBuilder::on(&top)
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .caption("Error of each layer", (FAMILY, 20))
        .build_cartesian_2d(z0..z1, 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("height z (mm)")
        .y_desc("error (mm)")
        .label_style((FAMILY, 16))
        .axis_desc_style((FAMILY, 18))
        .draw()?;
    let blue = RGBColor(31, 119, 180);
    let red = RGBColor(214, 39, 40);
    chart
        .draw_series(LineSeries::new(
            [(z0, tol), (z1, tol)],
            ShapeStyle::from(&BLACK).stroke_width(2),
        ))?
        .label(format!("tolerance {tol} mm"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 24, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(
            predicted
                .iter()
                .map(|&p| Circle::new(clip(p), 4, blue.filled())),
        )?
        .label(format!("predicted ({})", plan.prediction))
        .legend(move |(x, y)| Circle::new((x + 12, y), 4, blue.filled()));
    if !exact.is_empty() {
        chart
            .draw_series(
                exact
                    .iter()
                    .map(|&p| TriangleMarker::new(clip(p), 6, red.filled())),
            )?
            .label("exact (measured on the layered part)")
            .legend(move |(x, y)| TriangleMarker::new((x + 12, y), 6, red.filled()));
    }
    let off: Vec<(f64, f64)> = predicted
        .iter()
        .chain(&exact)
        .filter(|p| p.1 > ymax)
        .map(|&p| clip(p))
        .collect();
    if !off.is_empty() {
        chart
            .draw_series(off.iter().map(|&p| Cross::new(p, 7, BLACK.stroke_width(2))))?
            .label(format!("off the scale (over {ymax:.3} mm)"))
            .legend(|(x, y)| Cross::new((x + 12, y), 6, BLACK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FAMILY, 16))
        .draw()?;

    // Thickness against height: each layer a bar over its span.
    let tmax = layers.iter().map(|l| l.thickness).fold(0.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&bottom)
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .caption("Layer thickness", (FAMILY, 20))
        .build_cartesian_2d(z0..z1, 0.0..tmax.max(f64::MIN_POSITIVE))?;
    chart
        .configure_mesh()
        .x_desc("height z (mm)")
        .y_desc("thickness (mm)")
        .label_style((FAMILY, 16))
        .axis_desc_style((FAMILY, 18))
        .draw()?;
    let green = RGBColor(44, 160, 44);
    chart.draw_series(layers.iter().map(|l| {
        Rectangle::new(
            [(l.z_bottom, 0.0), (l.z_top, l.thickness)],
            ShapeStyle::from(&green.mix(0.55)).filled(),
        )
    }))?;
    chart.draw_series(layers.iter().map(|l| {
        Rectangle::new(
            [(l.z_bottom, 0.0), (l.z_top, l.thickness)],
            ShapeStyle::from(&green).stroke_width(1),
        )
    }))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_font_is_a_truetype_font() {
        // TrueType files start with the version 0x00010000.
        assert_eq!(&FONT[..4], &[0, 1, 0, 0]);
    }
}

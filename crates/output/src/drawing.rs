//! The cutting drawing of a layer (SVG): its bottom and top outlines (the
//! ruling ends as cut), where the cut starts and which way it runs, and a
//! label. Every layer of a plan is drawn in the same frame (the part's box
//! seen from above) so that layers can be compared.

use std::fmt::Write;

use glam::DVec2;
use trusurf_slicer::{CutLayer, Layer};

/// Width of a drawing (SVG user units, about pixels).
pub const DRAWING_WIDTH: f64 = 640.0;
/// Most points drawn per outline (a drawing is a picture, not the
/// program: longer outlines are thinned evenly, their ends kept).
pub const MAX_DRAWING_POINTS: usize = 800;

/// The frame every drawing of a plan shares: the part's box from above.
#[derive(Clone, Copy, Debug)]
pub struct DrawingFrame {
    /// Lowest x and y (mm).
    pub min: DVec2,
    /// Highest x and y (mm).
    pub max: DVec2,
}

impl DrawingFrame {
    /// The frame of every layer of `cut`.
    pub fn of(cut: &[CutLayer]) -> Self {
        let (mut min, mut max) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for c in cut {
            let r = &c.rulings;
            for (li, l) in r.loops.iter().enumerate() {
                for k in 0..l.len() {
                    if let Some((b, t)) = r.ends(li, k) {
                        min = min.min(b.truncate()).min(t.truncate());
                        max = max.max(b.truncate()).max(t.truncate());
                    }
                }
            }
        }
        if !min.is_finite() {
            (min, max) = (DVec2::ZERO, DVec2::ONE);
        }
        Self { min, max }
    }
}

/// Escapes text for SVG and HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The drawing of `layer`, cut as `cut`, in `frame`.
pub fn layer_drawing(frame: &DrawingFrame, layer: &Layer, cut: &CutLayer) -> String {
    let margin = 30.0;
    let label_h = 48.0;
    let size = (frame.max - frame.min).max(DVec2::splat(1e-9));
    let scale = (DRAWING_WIDTH - 2.0 * margin) / size.x.max(size.y);
    let height = size.y * scale + 2.0 * margin + label_h;
    let to = |p: DVec2| {
        let q = (p - frame.min) * scale;
        (margin + q.x, label_h + margin + (size.y * scale - q.y))
    };
    let r = &cut.rulings;
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{DRAWING_WIDTH:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {DRAWING_WIDTH:.0} {height:.0}\" font-family=\"sans-serif\">"
    );
    let _ = write!(
        s,
        "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\
         <text x=\"{margin}\" y=\"20\" font-size=\"15\" font-weight=\"bold\">Layer {} of the plan: z {:.3} to {:.3} mm</text>\
         <text x=\"{margin}\" y=\"38\" font-size=\"12\">sheet {} ({:.3} mm), {} loop(s), {} rulings; bottom outline solid, top dashed</text>",
        layer.index + 1,
        r.z_bottom,
        r.z_top,
        escape(layer.sheet.as_deref().unwrap_or("made to measure")),
        layer.thickness,
        r.loops.len(),
        r.loops.iter().map(Vec::len).sum::<usize>()
    );
    for (li, l) in r.loops.iter().enumerate() {
        let n = l.len();
        if n == 0 {
            continue;
        }
        let step = n.div_ceil(MAX_DRAWING_POINTS).max(1);
        let ends: Vec<_> = (0..n).step_by(step).filter_map(|k| r.ends(li, k)).collect();
        for (top, style) in [
            (false, "stroke=\"#1f77b4\" stroke-width=\"1.6\""),
            (
                true,
                "stroke=\"#d62728\" stroke-width=\"1.2\" stroke-dasharray=\"5 3\"",
            ),
        ] {
            let pts: Vec<String> = ends
                .iter()
                .map(|(b, t)| {
                    let (x, y) = to(if top { t.truncate() } else { b.truncate() });
                    format!("{x:.2},{y:.2}")
                })
                .collect();
            let _ = write!(
                s,
                "<polygon points=\"{}\" fill=\"none\" {style}/>",
                pts.join(" ")
            );
        }
        // The start (the first ruling) and the direction of the cut.
        if let (Some((b0, _)), Some((b1, _))) =
            (r.ends(li, 0), r.ends(li, (n / 24).clamp(1, n - 1)))
        {
            let (x0, y0) = to(b0.truncate());
            let (x1, y1) = to(b1.truncate());
            let d = DVec2::new(x1 - x0, y1 - y0).normalize_or_zero() * 18.0;
            let _ = write!(
                s,
                "<circle cx=\"{x0:.2}\" cy=\"{y0:.2}\" r=\"4\" fill=\"#2ca02c\"/>\
                 <line x1=\"{x0:.2}\" y1=\"{y0:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" stroke=\"#2ca02c\" stroke-width=\"2\" marker-end=\"url(#arrow)\"/>\
                 <text x=\"{:.2}\" y=\"{:.2}\" font-size=\"11\" fill=\"#2ca02c\">start {}</text>",
                x0 + d.x,
                y0 + d.y,
                x0 + 6.0,
                y0 - 6.0,
                li + 1
            );
        }
    }
    // A scale bar: a round length near a fifth of the frame.
    let target = size.x.max(size.y) / 5.0;
    let bar = 10f64.powf(target.log10().floor());
    let bar = [1.0, 2.0, 5.0]
        .iter()
        .map(|m| m * bar)
        .filter(|b| *b <= target)
        .fold(bar, f64::max);
    let y = height - 12.0;
    let _ = write!(
        s,
        "<line x1=\"{margin}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"black\" stroke-width=\"2\"/>\
         <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\">{bar} mm</text>",
        margin + bar * scale,
        margin + bar * scale + 6.0,
        y + 4.0
    );
    let _ = write!(
        s,
        "<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"5\" refY=\"5\" markerWidth=\"6\" markerHeight=\"6\" orient=\"auto-start-reverse\"><path d=\"M 0 0 L 10 5 L 0 10 z\" fill=\"#2ca02c\"/></marker></defs></svg>"
    );
    s
}

//! `report.html`: one self-contained page (no network, no external files)
//! with a plan's settings, its layer table, the error plots and every
//! layer's cutting drawing, for a person to check before cutting.

use std::fmt::Write;

use trusurf_slicer::Plan;

use crate::drawing::escape;
use crate::nc::NcProgram;

/// What the report shows.
pub struct ReportInput<'a> {
    /// Page title (the model and the job).
    pub title: &'a str,
    /// The settings, as the plan JSON has them (shown as a table).
    pub settings: &'a serde_json::Value,
    /// The plan.
    pub plan: &'a Plan,
    /// The tolerance (mm).
    pub tolerance: f64,
    /// The plots (SVG text).
    pub plot_svg: &'a str,
    /// Each layer's drawing (SVG text), in order.
    pub drawings: &'a [String],
    /// Each layer's program.
    pub programs: &'a [NcProgram],
    /// The other files written beside the report.
    pub files: &'a [String],
}

fn mm(x: Option<f64>) -> String {
    x.map_or("unbounded".into(), |x| format!("{x:.5}"))
}

/// The page.
pub fn report_html(r: &ReportInput<'_>) -> String {
    let p = r.plan;
    let s = &p.summary;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\
<style>body{{font-family:sans-serif;margin:24px;color:#222;max-width:1100px}}\
table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #bbb;padding:3px 7px;text-align:right}}\
th{{background:#eee}}td.l,th.l{{text-align:left}}tr.over td,td.over,.warning{{background:#fde0e0}}\
.drawings{{display:flex;flex-wrap:wrap;gap:12px}}.drawings figure{{margin:0;border:1px solid #ddd}}\
.drawings svg{{width:320px;height:auto}}</style></head><body>",
        escape(r.title)
    );
    let _ = write!(h, "<h1>{}</h1>", escape(r.title));
    let over_exact = s.layers_over_tolerance_actual;
    let _ = write!(
        h,
        "<p id=\"summary\">{} layers, build height {:.3} mm, tolerance {} mm; largest predicted error {} mm ({} layer(s) over); largest exact error {} ({}).</p>",
        s.layers,
        s.build_height,
        r.tolerance,
        mm(s.max_predicted_error),
        s.layers_over_tolerance,
        s.max_actual_error
            .map_or("not measured".into(), |e| format!("{e:.5} mm")),
        over_exact.map_or("run with --verify to measure it".into(), |n| format!(
            "{n} layer(s) over"
        ))
    );
    // Programs the machine cannot cut as written.
    let beyond: Vec<&NcProgram> = r.programs.iter().filter(|p| !p.machine_reaches).collect();
    if let Some(worst) = beyond
        .iter()
        .max_by(|a, b| a.max_taper.total_cmp(&b.max_taper))
    {
        let _ = write!(
            h,
            "<p id=\"taper\" class=\"warning\">{} program(s) tilt the wire or tool further than the machine reaches, up to {:.2} degrees ({}): they cannot be cut as written (the layer table's taper column; <code>--max-tilt machine</code> plans within the machine's reach).</p>",
            beyond.len(),
            worst.max_taper,
            escape(&worst.file)
        );
    }
    // Settings.
    let _ = write!(h, "<h2>Settings</h2><table id=\"settings\">");
    if let Some(obj) = r.settings.as_object() {
        for (k, v) in obj {
            let v = match v {
                serde_json::Value::String(s) => s.clone(),
                other => other.to_string(),
            };
            let v = if v.len() > 300 {
                format!(
                    "{}...",
                    &v[..v.char_indices().nth(300).map_or(v.len(), |c| c.0)]
                )
            } else {
                v
            };
            let _ = write!(
                h,
                "<tr><th class=\"l\">{}</th><td class=\"l\">{}</td></tr>",
                escape(k),
                escape(&v)
            );
        }
    }
    let _ = write!(h, "</table>");
    // The plots.
    let _ = write!(
        h,
        "<h2>Error and thickness of every layer</h2><div id=\"plot\">{}</div>",
        strip_xml_declaration(r.plot_svg)
    );
    // The layer table.
    let _ = write!(
        h,
        "<h2>Layers</h2><table id=\"layers\"><thead><tr><th>layer</th><th>z bottom</th><th>z top</th><th>thickness</th><th class=\"l\">sheet</th>\
<th>predicted</th><th>exact</th><th>most inside</th><th>most outside</th><th class=\"l\">limited by</th><th>loops</th><th>rulings</th><th>crossings</th><th>taper (deg)</th><th class=\"l\">program</th></tr></thead><tbody>"
    );
    for (k, l) in p.layers.iter().enumerate() {
        let over = l
            .actual_error
            .map_or(!l.within_tolerance, |e| e > r.tolerance);
        let prog = r.programs.get(k);
        let _ = write!(
            h,
            "<tr{}><td>{}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td{}>{}</td><td class=\"l\">{}</td></tr>",
            if over { " class=\"over\"" } else { "" },
            l.index + 1,
            l.z_bottom + 0.0,
            l.z_top + 0.0,
            l.thickness,
            escape(l.sheet.as_deref().unwrap_or("made to measure")),
            mm(l.predicted_error),
            l.actual_error.map_or("-".into(), |e| format!("{e:.5}")),
            l.actual_inside.map_or("-".into(), |e| format!("{e:.5}")),
            l.actual_outside.map_or("-".into(), |e| format!("{e:.5}")),
            serde_json::to_value(l.limited_by)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default(),
            l.loops,
            prog.map_or(0, |p| p.rulings),
            l.crossings.len(),
            // (Red where the machine does not reach it.)
            if prog.is_some_and(|p| !p.machine_reaches) {
                " class=\"over\""
            } else {
                ""
            },
            prog.map_or("-".into(), |p| format!("{:.2}", p.max_taper)),
            prog.map_or(String::new(), |p| escape(&p.file))
        );
    }
    let _ = write!(h, "</tbody></table>");
    // Drawings.
    let _ = write!(
        h,
        "<h2>Cutting drawings</h2><p>Each layer from above, in the part's frame: bottom outline solid, top outline dashed, the start of each loop and its direction in green.</p><div class=\"drawings\" id=\"drawings\">"
    );
    for (k, d) in r.drawings.iter().enumerate() {
        let _ = write!(
            h,
            "<figure>{}<figcaption>layer {}</figcaption></figure>",
            d,
            k + 1
        );
    }
    let _ = write!(h, "</div><h2>Files</h2><ul>");
    for f in r.files {
        let _ = write!(h, "<li>{}</li>", escape(f));
    }
    // A check a browser runs: the page says what it shows.
    let _ = writeln!(
        h,
        "</ul><script>\
window.addEventListener('error', function (e) {{ document.body.setAttribute('data-errors', String(e.message)); }});\
document.body.setAttribute('data-layers', String(document.querySelectorAll('#layers tbody tr').length));\
document.body.setAttribute('data-plots', String(document.querySelectorAll('#plot svg').length));\
document.body.setAttribute('data-drawings', String(document.querySelectorAll('#drawings svg').length));\
</script></body></html>"
    );
    h
}

/// SVG text without its XML declaration, to sit inside HTML.
fn strip_xml_declaration(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}

//! `trusurf section` and `trusurf slice`.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use serde::Serialize;
use trusurf_geometry::Model;
use trusurf_slicer::contour::{analyse_loop, DEFAULT_CREASE_ANGLE};
use trusurf_slicer::measures::{
    cusp_height, in_plane_difference, limited_cutting, limited_tilt, tilted_ruling_errors,
};
use trusurf_slicer::plan::AUTO_MAX_ALPHA_DEG;
use trusurf_slicer::{
    ContourPoints, Edges, Inflection, Measure, Placement, Plan, PlanSettings, Planner,
    SectionOptions, Sectioner, ThicknessDb,
};

use crate::commands::{BboxJson, ModelArgs, OrientArgs};
use crate::files;

/// Smallest chord tolerance accepted by `section` (mm): far below any
/// cutting machine, and a bound on the points traced.
const MIN_CHORD_TOLERANCE: f64 = 1e-6;

/// Arguments of `trusurf section`.
#[derive(Debug, Args)]
pub struct SectionArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    orient: OrientArgs,
    /// Height of the cutting plane (mm, after orientation).
    #[arg(long, allow_hyphen_values = true)]
    z: f64,
    /// Print JSON instead of a summary.
    #[arg(long)]
    json: bool,
    /// Analyse this many points per loop (junctions and creases are kept).
    #[arg(long, value_name = "N", conflicts_with = "spacing")]
    points: Option<usize>,
    /// Analyse one point every MM along each loop.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    spacing: Option<f64>,
    /// Layer thickness for the per-point errors (mm).
    #[arg(long, value_name = "MM", default_value_t = 1.0)]
    thickness: f64,
    /// Largest distance between the traced polyline and the curve (mm;
    /// default 0.001, or 1e-5 of the part's size if smaller).
    #[arg(long, value_name = "MM")]
    chord_tol: Option<f64>,
    /// Largest tilt of a ruling from the layer axis (degrees), as `slice
    /// --max-tilt`: the per-point errors and cutting vectors of rulings
    /// limited to it.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    max_tilt: Option<f64>,
    #[command(flatten)]
    join: JoinArgs,
}

/// `slice --max-tilt`: degrees, or the machine's own reach.
#[derive(Clone, Copy, Debug)]
enum TiltArg {
    Degrees(f64),
    Machine,
}

fn tilt_arg(s: &str) -> Result<TiltArg, String> {
    match s {
        "machine" => Ok(TiltArg::Machine),
        _ => s
            .parse()
            .map(TiltArg::Degrees)
            .map_err(|_| format!("{s:?} is neither a number of degrees nor `machine`")),
    }
}

/// `--max-tilt` in radians, checked: more than 0 and at most 90 degrees.
fn max_tilt(deg: Option<f64>) -> Result<Option<f64>> {
    match deg {
        Some(deg) if !(deg > 0.0 && deg <= 90.0) => {
            bail!("--max-tilt must be an angle of more than 0 and at most 90 degrees, not {deg}")
        }
        deg => Ok(deg.map(f64::to_radians)),
    }
}

/// How loops are closed across gaps between faces.
#[derive(Debug, Args)]
pub(crate) struct JoinArgs {
    /// Largest gap (mm) closed when chaining section pieces into loops
    /// (default: twice the widest gap measured between the model's faces,
    /// at least 0.001 mm, at most 0.05 mm or 1e-4 of the part's size).
    #[arg(long, value_name = "MM")]
    join_tol: Option<f64>,
}

impl JoinArgs {
    /// The section settings for `model`.
    pub(crate) fn options(&self, model: &Model) -> Result<SectionOptions> {
        match self.join_tol {
            // The user's join tolerance: no gaps to measure.
            Some(j) if j > 0.0 && j.is_finite() => Ok(SectionOptions {
                join_tolerance: j,
                ..SectionOptions::for_size(trusurf_slicer::section::model_size(model))
            }),
            Some(_) => bail!("--join-tol must be a positive number of mm"),
            None => Ok(SectionOptions::for_model(model).0),
        }
    }
}

/// Measure names on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum MeasureArg {
    Inplane,
    Cusp,
    Auto,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum InflectionArg {
    None,
    Halve,
    Max3,
    /// Every layer judged by its exact error (the guaranteed tolerance).
    Exact,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum EdgesArg {
    Sloped,
    Square,
}

/// Arguments of `trusurf slice`.
#[derive(Debug, Args)]
pub struct SliceArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    orient: OrientArgs,
    /// Maximum allowable error (mm).
    #[arg(
        long,
        value_name = "MM",
        default_value_t = 0.1,
        allow_hyphen_values = true
    )]
    tol: f64,
    /// Error measure.
    #[arg(long, value_enum, default_value = "auto")]
    measure: MeasureArg,
    /// Largest slope (degrees from the layer plane) judged in plane by `auto`.
    #[arg(long, value_name = "DEG", default_value_t = AUTO_MAX_ALPHA_DEG)]
    auto_alpha: f64,
    /// Sheet thicknesses available (mm), e.g. 0.2,0.5,1,2,5,10.
    #[arg(
        long,
        value_name = "T1,T2,...",
        conflicts_with = "stock",
        allow_hyphen_values = true
    )]
    thicknesses: Option<String>,
    /// Stock file (TOML: [[sheet]] name, thickness; or thicknesses = [..]).
    #[arg(long, value_name = "FILE.toml")]
    stock: Option<PathBuf>,
    /// Layers with an inflection: no change, halve the tolerance, judge by
    /// the largest of three curvatures, or judge every layer by its exact
    /// error (`exact`: the tolerance guaranteed).
    #[arg(long, value_enum, default_value = "none")]
    inflection: InflectionArg,
    /// The same as `--inflection exact`: every layer's exact error within
    /// the tolerance, or marked `limited_by: thinnest_sheet`.
    #[arg(long, conflicts_with = "inflection")]
    guarantee: bool,
    /// Measure the exact error of every layer (in-plane difference and
    /// cusp height against the exact CAD geometry) and report it beside
    /// the prediction.
    #[arg(long)]
    verify: bool,
    /// Constant layers of this thickness (baseline).
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    uniform: Option<f64>,
    /// Edge style: sloped (TruSurf) or square (baseline).
    #[arg(long, value_enum, default_value = "sloped")]
    edges: EdgesArg,
    /// Write the plan as JSON to this file, or `-` for stdout.
    #[arg(long, value_name = "PATH|-")]
    json: Option<PathBuf>,
    /// Plot each layer's predicted (and, with --verify or --guarantee,
    /// exact) error against height with the tolerance, above the layer
    /// thickness against height: an .svg or .png file.
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    plot: Option<PathBuf>,
    /// Where the rulings sit across the surface: touching at mid-height
    /// (the paper), the part always outside the CAD surface (outtol),
    /// always inside (intol), or half way (minerr).
    #[arg(long, value_enum, default_value = "mid")]
    placement: PlacementArg,
    /// Largest tilt of a ruling from the layer axis (degrees), or
    /// `machine`: the `max_taper` of the `--machine` the programs are for.
    /// The reach of the wire or tool that cuts the layers: steeper rulings
    /// are limited to it, no longer tangent to the surface, and predicted
    /// and measured so. Default: the surface's own slope, however flat.
    #[arg(long, value_name = "DEG|machine", allow_hyphen_values = true, value_parser = tilt_arg)]
    max_tilt: Option<TiltArg>,
    /// Write everything for the shop floor into this folder: plan.json, one
    /// NC program per layer and nc/index.json, part.stl, a cutting drawing
    /// per layer, the error plots and report.html.
    #[arg(long, value_name = "DIR")]
    emit: Option<PathBuf>,
    /// The machine the NC programs are for: a shipped profile (hotwire,
    /// wire-edm, 5axis) or a TOML file.
    #[arg(
        long,
        value_name = "NAME|FILE",
        default_value = "hotwire",
        requires = "emit"
    )]
    machine: String,
    /// Write the layered part as built (each layer a closed solid through
    /// its rulings) as binary STL.
    #[arg(long, value_name = "FILE.stl")]
    stl: Option<PathBuf>,
    /// Judge each layer at this many points per loop (default: every exact
    /// point the tracer finds; junctions and creases are always kept).
    #[arg(long, value_name = "N", conflicts_with = "spacing")]
    points: Option<usize>,
    /// Judge each layer at one point every MM along its loops.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    spacing: Option<f64>,
    /// Fail (exit code 1, after writing the plan) when some layer's contour
    /// leaves pieces that do not close into loops.
    #[arg(long)]
    strict: bool,
    #[command(flatten)]
    join: JoinArgs,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum PlacementArg {
    Mid,
    Outtol,
    Intol,
    Minerr,
}

impl From<PlacementArg> for Placement {
    fn from(p: PlacementArg) -> Self {
        match p {
            PlacementArg::Mid => Placement::Mid,
            PlacementArg::Outtol => Placement::Outtol,
            PlacementArg::Intol => Placement::Intol,
            PlacementArg::Minerr => Placement::Minerr,
        }
    }
}

#[derive(Serialize)]
struct LoopJson {
    points: Vec<[f64; 2]>,
    length: f64,
    area: f64,
    outer: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    samples: Option<Vec<SampleJson>>,
}

#[derive(Serialize)]
struct SampleJson {
    xyz: [f64; 3],
    face: usize,
    junction: bool,
    crease: bool,
    normal: [f64; 3],
    tangent: [f64; 3],
    c: [f64; 3],
    alpha_deg: f64,
    kappa: Option<f64>,
    cusp: Option<f64>,
    inplane_top: Option<f64>,
    inplane_bottom: Option<f64>,
}

#[derive(Serialize)]
struct SectionJson {
    z: f64,
    loops: Vec<LoopJson>,
    open_ends: Vec<[f64; 4]>,
    open_pieces: Vec<OpenPieceJson>,
    open_length: f64,
    /// Where a loop was closed across a gap wider than the file's stated
    /// resolution: `[x, y, z, gap]`.
    wide_joins: Vec<[f64; 4]>,
    join_tolerance: f64,
    chord_tolerance: f64,
}

/// A piece of a section that does not close.
#[derive(Serialize)]
pub(crate) struct OpenPieceJson {
    points: Vec<[f64; 2]>,
    length: f64,
    /// Distance from its ends to the nearest other free end (null: none).
    gap: Option<f64>,
    start: [f64; 2],
    end: [f64; 2],
}

impl From<&trusurf_slicer::OpenPiece> for OpenPieceJson {
    fn from(p: &trusurf_slicer::OpenPiece) -> Self {
        let xy = |q: &trusurf_slicer::SectionPoint| [q.xyz.x, q.xyz.y];
        Self {
            points: p.points.iter().map(xy).collect(),
            length: p.length,
            gap: finite(p.gap),
            start: p.points.first().map_or([f64::NAN; 2], xy),
            end: p.points.last().map_or([f64::NAN; 2], xy),
        }
    }
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn oriented_model(model: &ModelArgs, orient: &OrientArgs) -> Result<Model> {
    let m = files::load(&model.source(), &model.read_options()?)?;
    Ok(m.oriented(orient.orientation()?))
}

/// `trusurf section`.
pub fn section(a: &SectionArgs) -> Result<()> {
    if a.chord_tol.is_some_and(|c| !(c >= MIN_CHORD_TOLERANCE)) {
        bail!("--chord-tol must be a number of mm of at least {MIN_CHORD_TOLERANCE}");
    }
    if !(a.thickness > 0.0) {
        bail!("--thickness must be a positive number of mm");
    }
    if a.points == Some(0) {
        bail!("--points must be at least 1");
    }
    if a.spacing.is_some_and(|mm| !(mm > 0.0)) {
        bail!("--spacing must be a positive number of mm");
    }
    let tilt = max_tilt(a.max_tilt)?;
    let model = oriented_model(&a.model, &a.orient)?;
    let mut opts = a.join.options(&model)?;
    if let Some(c) = a.chord_tol {
        opts.chord_tolerance = c;
    }
    let s = Sectioner::new(&model, opts);
    let (zmin, zmax) = s.z_range();
    if !(a.z >= zmin && a.z <= zmax) {
        bail!(
            "--z {} is outside the part, which spans z {zmin:.6} .. {zmax:.6} mm",
            a.z
        );
    }
    let sec = s.section(a.z);
    for p in &sec.open_pieces {
        let (Some(p0), Some(p1)) = (p.points.first(), p.points.last()) else {
            continue;
        };
        eprintln!(
            "trusurf: warning: z = {}: an open piece {:.6} mm long from ({:.6}, {:.6}) to ({:.6}, {:.6}): gap {:.3e} mm",
            a.z, p.length, p0.xyz.x, p0.xyz.y, p1.xyz.x, p1.xyz.y, p.gap
        );
    }
    if sec.loops.is_empty() {
        eprintln!("trusurf: warning: no closed loop at z = {}", a.z);
    }
    let analyse = a.points.is_some() || a.spacing.is_some();
    let loops: Vec<LoopJson> = sec
        .loops
        .iter()
        .map(|l| {
            let samples = analyse.then(|| {
                let l = s.resample_loop(l, a.points, a.spacing);
                analyse_loop(&model, &l, DEFAULT_CREASE_ANGLE)
                    .iter()
                    .map(|p| {
                        // (The ruling limited to the tilt, where it leans
                        // further: its errors and direction.)
                        let limited = tilt.filter(|m| p.alpha.abs() > *m);
                        let errors = |k: f64| match limited {
                            Some(m) => {
                                let beta = limited_tilt(p.alpha, m);
                                tilted_ruling_errors(a.thickness, p.alpha, k, beta)
                            }
                            None => {
                                let (top, bottom) = in_plane_difference(a.thickness, p.alpha, k);
                                (top, bottom, cusp_height(a.thickness, p.alpha, k))
                            }
                        };
                        let (top, bottom, cusp) =
                            p.kappa.map_or((f64::NAN, f64::NAN, f64::NAN), errors);
                        let c = limited.map_or(p.cutting, |m| limited_cutting(p.cutting, m));
                        SampleJson {
                            xyz: p.at.xyz.to_array(),
                            face: p.at.face,
                            junction: p.at.junction,
                            crease: p.crease,
                            normal: p.normal.to_array(),
                            tangent: p.tangent.to_array(),
                            c: c.to_array(),
                            alpha_deg: p.alpha.to_degrees(),
                            kappa: p.kappa,
                            cusp: finite(cusp),
                            inplane_top: finite(top),
                            inplane_bottom: finite(bottom),
                        }
                    })
                    .collect()
            });
            LoopJson {
                points: l.points.iter().map(|p| [p.xyz.x, p.xyz.y]).collect(),
                length: l.length,
                area: l.area,
                outer: l.outer,
                samples,
            }
        })
        .collect();
    let j = SectionJson {
        z: a.z,
        loops,
        open_ends: sec
            .open_ends()
            .iter()
            .map(|e| [e.at.x, e.at.y, e.at.z, e.gap])
            .collect(),
        open_pieces: sec.open_pieces.iter().map(OpenPieceJson::from).collect(),
        open_length: sec.open_length(),
        wide_joins: sec
            .wide_joins
            .iter()
            .map(|e| [e.at.x, e.at.y, e.at.z, e.gap])
            .collect(),
        join_tolerance: s.options().join_tolerance,
        chord_tolerance: s.options().chord_tolerance,
    };
    if let Some(w) = sec.wide_joins.iter().max_by(|a, b| a.gap.total_cmp(&b.gap)) {
        eprintln!(
            "trusurf: note: z = {}: {} join(s) closed across gaps wider than the file's resolution ({:.3e} mm); widest {:.3e} mm at ({:.6}, {:.6})",
            a.z,
            sec.wide_joins.len(),
            model.info.resolution_mm,
            w.gap,
            w.at.x,
            w.at.y
        );
    }
    if a.json {
        out!("{}", serde_json::to_string(&j)?);
        return Ok(());
    }
    out!(
        "z = {} mm: {} loop(s), total length {:.6} mm, net area {:.6} mm^2",
        a.z,
        j.loops.len(),
        sec.total_length(),
        sec.net_area()
    );
    for (k, l) in j.loops.iter().enumerate() {
        out!(
            "  loop {k}: {:<5} length {:>14.6} mm  area {:>16.6} mm^2  {} points",
            if l.outer { "outer" } else { "hole" },
            l.length,
            l.area,
            l.points.len()
        );
        if let Some(samples) = &l.samples {
            out!(
                "      {:>10} {:>10} {:>8} {:>12} {:>10} {:>10}",
                "x",
                "y",
                "alpha",
                "kappa",
                "cusp",
                "inplane"
            );
            for p in samples {
                let ip = p.inplane_top.zip(p.inplane_bottom).map(|(a, b)| a.max(b));
                out!(
                    "      {:>10.4} {:>10.4} {:>8.3} {:>12} {:>10} {:>10}{}",
                    p.xyz[0],
                    p.xyz[1],
                    p.alpha_deg,
                    p.kappa.map_or("-".into(), |k| format!("{k:.6}")),
                    p.cusp.map_or("-".into(), |c| format!("{c:.6}")),
                    ip.map_or("inf".into(), |c| format!("{c:.6}")),
                    if p.crease {
                        "  crease"
                    } else if p.junction {
                        "  junction"
                    } else {
                        ""
                    }
                );
            }
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct ModelJson {
    source: String,
    surfaces: usize,
    bbox: BboxJson,
}

/// The settings the report shows.
#[derive(Serialize)]
struct EmitSettings<'a> {
    model: &'a str,
    #[serde(flatten)]
    settings: &'a PlanSettings,
    placement: Placement,
    machine: &'a str,
}

#[derive(Serialize)]
struct PlanJson<'a> {
    settings: &'a PlanSettings,
    /// Where the rulings sit across the surface.
    placement: Placement,
    model: ModelJson,
    #[serde(flatten)]
    plan: &'a Plan,
}

fn stock(a: &SliceArgs) -> Result<ThicknessDb> {
    if let Some(list) = &a.thicknesses {
        let ts: Vec<f64> = list
            .split(',')
            .filter(|t| !t.trim().is_empty())
            .map(|t| {
                t.trim()
                    .parse::<f64>()
                    .with_context(|| format!("--thicknesses: {t:?} is not a number"))
            })
            .collect::<Result<_>>()?;
        return ThicknessDb::from_thicknesses(&ts).context("--thicknesses");
    }
    if let Some(p) = &a.stock {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        return ThicknessDb::from_toml(&text).with_context(|| p.display().to_string());
    }
    Ok(ThicknessDb::default_db())
}

/// `trusurf slice`.
pub fn slice(a: &SliceArgs) -> Result<()> {
    let db = stock(a)?;
    let mut settings = PlanSettings::new(a.tol, db);
    if !(0.0..=90.0).contains(&a.auto_alpha) {
        bail!("--auto-alpha must be between 0 and 90 degrees");
    }
    settings.measure = match a.measure {
        MeasureArg::Cusp => Measure::Cusp,
        MeasureArg::Inplane => Measure::Inplane,
        MeasureArg::Auto => Measure::Auto {
            max_alpha: a.auto_alpha.to_radians(),
        },
    };
    settings.inflection = match a.inflection {
        _ if a.guarantee => Inflection::Exact,
        InflectionArg::None => Inflection::None,
        InflectionArg::Halve => Inflection::Halve,
        InflectionArg::Max3 => Inflection::Max3,
        InflectionArg::Exact => Inflection::Exact,
    };
    settings.edges = match a.edges {
        EdgesArg::Sloped => Edges::Sloped,
        EdgesArg::Square => Edges::Square,
    };
    settings.uniform = a.uniform;
    // (The machine first: `--max-tilt machine` plans within its reach.)
    let machine = match &a.emit {
        Some(_) => Some(trusurf_output::MachineProfile::load(&a.machine)?),
        None => None,
    };
    settings.max_tilt = match (a.max_tilt, &machine) {
        (None, _) => None,
        (Some(TiltArg::Degrees(deg)), _) => max_tilt(Some(deg))?,
        (Some(TiltArg::Machine), Some(m)) => match m.max_taper {
            Some(deg) => max_tilt(Some(deg))?,
            None => bail!(
                "--max-tilt machine: machine {} states no max_taper (give --max-tilt DEG)",
                m.name
            ),
        },
        (Some(TiltArg::Machine), None) => {
            bail!("--max-tilt machine needs --emit (the programs' --machine)")
        }
    };
    settings.points = match (a.points, a.spacing) {
        (Some(0), _) => bail!("--points must be at least 1"),
        (Some(n), _) => Some(ContourPoints::PerLoop(n)),
        (None, Some(mm)) if !(mm > 0.0) => bail!("--spacing must be a positive number of mm"),
        (None, Some(mm)) => Some(ContourPoints::Spacing(mm)),
        (None, None) => None,
    };
    let model = oriented_model(&a.model, &a.orient)?;
    let s = Sectioner::new(&model, a.join.options(&model)?);
    let planner = Planner::new(&s, settings.clone())?;
    let bar = progress_bar();
    let mut plan = planner.plan(&mut |f| {
        if let Some(b) = &bar {
            b.set_position((f * 1000.0) as u64);
        }
    })?;
    let placement = Placement::from(a.placement);
    // The layers as cut, where anything needs them; verified as cut (a
    // plan by the exact error was measured at mid placement: moved
    // rulings are measured again).
    let placed = placement != Placement::Mid;
    let verify = a.verify || (placed && settings.inflection == Inflection::Exact);
    // (A plan by the exact error at mid placement was judged on its layers
    // as cut, crossings merged and listed: verified already.)
    let measure_again = verify && (placed || settings.inflection != Inflection::Exact);
    let judged_by = settings.judging_error();
    let cut = if measure_again || a.stl.is_some() || a.emit.is_some() {
        if let Some(b) = &bar {
            b.set_message("cutting");
        }
        planner.cut(&mut plan, placement)?
    } else {
        Vec::new()
    };
    if measure_again {
        if let Some(b) = &bar {
            b.set_message("verifying");
        }
        planner.verify_cut(&mut plan, &cut);
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    for l in plan.layers.iter().filter(|l| !l.crossings.is_empty()) {
        let c = &l.crossings[0];
        eprintln!(
            "trusurf: warning: layer {} (z {:.4}..{:.4}): {} pair(s) of neighbouring rulings crossed and were merged, the first at ({:.4}, {:.4}, {:.4}) (see crossings)",
            l.index + 1,
            l.z_bottom,
            l.z_top,
            l.crossings.len(),
            c.xyz[0],
            c.xyz[1],
            c.xyz[2]
        );
    }
    let name = std::path::Path::new(&model.info.source)
        .file_name()
        .map_or(model.info.source.clone(), |n| {
            n.to_string_lossy().to_string()
        });
    let title = format!(
        "{name}: {} layers, tolerance {} mm, inflection {}",
        plan.layers.len(),
        a.tol,
        serde_json::to_value(settings.inflection)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    );
    if let Some(p) = &a.plot {
        trusurf_output::plot_plan(&plan, a.tol, &title, p)?;
        eprintln!("wrote {}", p.display());
    }
    if let Some(p) = &a.stl {
        let mesh = trusurf_output::layered_part(&cut);
        mesh.write_stl(p, &model.info.source)
            .with_context(|| format!("cannot write {}", p.display()))?;
        eprintln!("wrote {} ({} triangles)", p.display(), mesh.triangles.len());
    }
    let bbox = s.bbox();
    let j = PlanJson {
        settings: &settings,
        placement,
        model: ModelJson {
            source: model.info.source.clone(),
            surfaces: model.faces.len(),
            bbox: bbox.into(),
        },
        plan: &plan,
    };
    let text = serde_json::to_string_pretty(&j)?;
    if let (Some(dir), Some(machine)) = (&a.emit, &machine) {
        let emitted = trusurf_output::emit(
            dir,
            &trusurf_output::EmitInput {
                plan: &plan,
                cut: &cut,
                plan_json: &text,
                settings: &serde_json::to_value(EmitSettings {
                    model: &name,
                    settings: &settings,
                    placement,
                    machine: &machine.name,
                })?,
                machine,
                model_name: &name,
                tolerance: a.tol,
                title: &title,
            },
        )?;
        eprintln!(
            "wrote {} files into {} (open {})",
            emitted.files.len(),
            dir.display(),
            dir.join("report.html").display()
        );
        warn_beyond_taper(&plan, &emitted.beyond_taper, machine);
    }
    match &a.json {
        Some(p) if p.as_os_str() == "-" => {
            out!("{text}");
            return strictness(&plan, a.strict);
        }
        Some(p) => files::write_atomic(p, text.as_bytes())?,
        None => {}
    }
    print_table(&plan, a.tol, judged_by);
    for w in model.info.warnings.iter().chain(&plan.warnings) {
        eprintln!("trusurf: warning: {w}");
    }
    if let Some(p) = &a.json {
        eprintln!("wrote {}", p.display());
    }
    strictness(&plan, a.strict)
}

/// One warning for the layers whose programs tilt further from the layer
/// axis than `machine` reaches (`beyond`: layer index and largest taper,
/// as `emit` found them): they cannot be cut as written.
fn warn_beyond_taper(
    plan: &Plan,
    beyond: &[(usize, f64)],
    machine: &trusurf_output::MachineProfile,
) {
    let (Some(max), Some(&(k, taper))) = (
        machine.max_taper,
        beyond.iter().max_by(|a, b| a.1.total_cmp(&b.1)),
    ) else {
        return;
    };
    let worst = &plan.layers[k];
    eprintln!(
        "trusurf: warning: {} layer(s) have rulings tilted further from the layer axis than machine {} reaches ({max} deg), up to {taper:.2} deg in layer {} (z {:.4}..{:.4}): their programs cannot be cut as written (see max_taper_deg in nc/index.json; --max-tilt machine plans within it)",
        beyond.len(),
        machine.name,
        worst.index + 1,
        worst.z_bottom,
        worst.z_top
    );
}

/// With `--strict`, open pieces anywhere are an error.
fn strictness(plan: &Plan, strict: bool) -> Result<()> {
    let n = plan.summary.heights_with_open_pieces;
    if strict && n > 0 {
        bail!("--strict: {n} layer(s) have contour pieces that do not close into loops (see open_pieces in the plan)");
    }
    Ok(())
}

fn progress_bar() -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(1000);
    b.set_style(
        indicatif::ProgressStyle::with_template("slicing {bar:40} {percent:>3}% {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(b)
}

fn print_table(plan: &Plan, tol: f64, judged_by: &str) {
    let exact = plan.summary.layers_over_tolerance_actual.is_some();
    out!(
        "{:>5} {:>10} {:>10} {:>9} {:>12} {:>12}  {:<5} {:<15} {:>5}",
        "layer",
        "z_bottom",
        "z_top",
        "t",
        "predicted",
        if exact { "exact" } else { "" },
        "infl",
        "limited_by",
        "loops"
    );
    let mm = |e: Option<f64>| e.map_or("unbounded".into(), |e| format!("{e:.6}"));
    for l in &plan.layers {
        let over_exact = exact && l.actual_error.is_none_or(|e| e > tol);
        out!(
            "{:>5} {:>10.4} {:>10.4} {:>9.4} {:>12} {:>12}  {:<5} {:<15} {:>5}{}",
            l.index,
            l.z_bottom + 0.0,
            l.z_top + 0.0,
            l.thickness,
            mm(l.predicted_error),
            if exact {
                mm(l.actual_error)
            } else {
                String::new()
            },
            if l.inflection { "yes" } else { "" },
            serde_json::to_value(l.limited_by)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default(),
            l.loops,
            match (l.within_tolerance, over_exact) {
                (true, false) => "",
                (false, false) => "  OVER (predicted)",
                (_, true) => "  OVER (exact)",
            }
        );
    }
    let s = &plan.summary;
    out!(
        "{} layers, build height {:.4} mm, max predicted error {} (tolerance {tol} mm), {} over tolerance by the {judged_by} error",
        s.layers,
        s.build_height,
        s.max_predicted_error.map_or("unbounded".into(), |e| format!("{e:.6} mm")),
        s.layers_over_tolerance
    );
    if let Some(n) = s.layers_over_tolerance_actual {
        out!(
            "exact: max error {}, {n} layer(s) over the tolerance",
            s.max_actual_error
                .map_or("unbounded".into(), |e| format!("{e:.6} mm")),
        );
    }
}

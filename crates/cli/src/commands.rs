//! The subcommands.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use serde::Serialize;
use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{Aabb, BuildOrientation, Model};

use crate::files::{self, ModelSource};

/// Adaptive slicing with sloping layer surfaces.
#[derive(Debug, Parser)]
#[command(name = "trusurf", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Units, surfaces and bounding box of a model.
    Info(InfoArgs),
    /// Write a built-in sample model as an IGES file.
    Sample(SampleArgs),
    /// Exact plane section of a model at one height.
    Section(crate::slicing::SectionArgs),
    /// Slice a model into adaptive layers with sloped edges.
    Slice(crate::slicing::SliceArgs),
}

/// Which model to read.
#[derive(Debug, Args)]
pub(crate) struct ModelArgs {
    /// The CAD model (IGES .igs/.iges).
    #[arg(required_unless_present = "sample", conflicts_with = "sample")]
    model: Option<PathBuf>,
    /// Use a built-in sample instead of a file (`case-study`).
    #[arg(long, value_name = "NAME")]
    sample: Option<String>,
    /// Units of the file's coordinates, replacing its header's (a unit
    /// name: mm, cm, m, in, ft, ...; or a number of mm per unit).
    #[arg(long, value_name = "UNIT")]
    units: Option<String>,
}

impl ModelArgs {
    /// How to read the file.
    pub(crate) fn read_options(&self) -> Result<trusurf_iges::ReadOptions> {
        let units_mm = match &self.units {
            None => None,
            Some(u) => Some(
                trusurf_iges::unit_mm_from_name(u)
                    .or_else(|| u.trim().parse::<f64>().ok().filter(|x| *x > 0.0 && x.is_finite()))
                    .with_context(|| {
                        format!("--units {u:?}: not a unit name (mm, cm, m, in, ft, ...) nor a positive number of mm")
                    })?,
            ),
        };
        Ok(trusurf_iges::ReadOptions { units_mm })
    }

    pub(crate) fn source(&self) -> ModelSource {
        match (&self.model, &self.sample) {
            (_, Some(s)) => ModelSource::Sample(s.clone()),
            (Some(p), None) => ModelSource::File(p.clone()),
            (None, None) => ModelSource::Sample("case-study".into()),
        }
    }
}

/// A model axis to build along.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Axis {
    X,
    Y,
    Z,
    #[value(name = "-x")]
    NegX,
    #[value(name = "-y")]
    NegY,
    #[value(name = "-z")]
    NegZ,
}

/// The build direction.
#[derive(Debug, Args)]
pub(crate) struct OrientArgs {
    /// Model axis that becomes the build direction (+z).
    #[arg(long, value_enum, conflicts_with = "up", allow_hyphen_values = true)]
    axis: Option<Axis>,
    /// Model direction that becomes the build direction, as DX,DY,DZ.
    #[arg(long, value_name = "DX,DY,DZ", allow_hyphen_values = true)]
    up: Option<String>,
}

impl OrientArgs {
    pub(crate) fn orientation(&self) -> Result<BuildOrientation> {
        let up = match (self.axis, &self.up) {
            (Some(a), _) => match a {
                Axis::X => DVec3::X,
                Axis::Y => DVec3::Y,
                Axis::Z => DVec3::Z,
                Axis::NegX => -DVec3::X,
                Axis::NegY => -DVec3::Y,
                Axis::NegZ => -DVec3::Z,
            },
            (None, Some(s)) => {
                let v: Vec<f64> = s
                    .split(',')
                    .map(|t| t.trim().parse::<f64>())
                    .collect::<Result<_, _>>()
                    .with_context(|| format!("--up {s:?}: expected three numbers DX,DY,DZ"))?;
                if v.len() != 3 {
                    bail!("--up {s:?}: expected three numbers DX,DY,DZ");
                }
                DVec3::new(v[0], v[1], v[2])
            }
            (None, None) => DVec3::Z,
        };
        BuildOrientation::from_up(up)
            .with_context(|| format!("build direction {up} is zero or not finite"))
    }
}

#[derive(Debug, Args)]
struct InfoArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    orient: OrientArgs,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct SampleArgs {
    /// Sample name (`case-study`).
    name: String,
    /// Output IGES file.
    #[arg(short, long, value_name = "FILE.igs")]
    output: PathBuf,
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Info(a) => info(&a),
        Command::Sample(a) => write_sample(&a),
        Command::Section(a) => crate::slicing::section(&a),
        Command::Slice(a) => crate::slicing::slice(&a),
    }
}

#[derive(Serialize)]
pub(crate) struct BboxJson {
    min: [f64; 3],
    max: [f64; 3],
}

impl From<Aabb> for BboxJson {
    fn from(b: Aabb) -> Self {
        Self {
            min: b.min.to_array(),
            max: b.max.to_array(),
        }
    }
}

#[derive(Serialize)]
struct SurfaceJson {
    index: usize,
    entity_type: u32,
    de: usize,
    surface_type: u32,
    surface_de: usize,
    degree: [usize; 2],
    control_net: [usize; 2],
    rational: bool,
    trimmed: bool,
    holes: usize,
    /// Per trimming loop (outer first): which form of the file's curves
    /// is used and how far apart the two forms were.
    trim_loops: Vec<TrimLoopJson>,
}

#[derive(Serialize)]
struct TrimLoopJson {
    source: &'static str,
    deviation_mm: Option<f64>,
    model_on_surface: Option<bool>,
}

#[derive(Serialize)]
struct InfoJson {
    source: String,
    units: String,
    scale_to_mm: f64,
    resolution_mm: f64,
    surfaces: usize,
    entity_counts: BTreeMap<String, usize>,
    build_direction: [f64; 3],
    bbox: BboxJson,
    surface_list: Vec<SurfaceJson>,
    gaps: GapsJson,
    warnings: Vec<String>,
}

/// The gaps measured between the faces.
#[derive(Serialize)]
struct GapsJson {
    /// Boundary curves with a neighbour within `search_radius_mm`.
    edges: usize,
    /// Boundary curves with none (the border of an open sheet).
    free_edges: usize,
    search_radius_mm: f64,
    largest_mm: Option<f64>,
    /// `[x, y, z]` of the widest gap.
    largest_at: Option<[f64; 3]>,
    /// Face index and DE number of the face of the widest gap.
    largest_face: Option<usize>,
    largest_face_de: Option<usize>,
    p50_mm: Option<f64>,
    p90_mm: Option<f64>,
    p99_mm: Option<f64>,
    /// Edges by decade of gap: up to `upto_mm`.
    histogram: Vec<HistogramJson>,
    /// The join tolerance a section uses by default (mm).
    join_tolerance_mm: f64,
    /// The file's stated resolution (mm).
    resolution_mm: f64,
}

#[derive(Serialize)]
struct HistogramJson {
    upto_mm: f64,
    edges: usize,
}

fn info_json(model: &Model, orientation: BuildOrientation) -> InfoJson {
    let oriented = model.oriented(orientation);
    let (options, gaps) = trusurf_slicer::SectionOptions::for_model(&oriented);
    let largest = gaps.largest();
    InfoJson {
        source: model.info.source.clone(),
        units: model.info.units.clone(),
        scale_to_mm: model.info.scale_to_mm,
        resolution_mm: model.info.resolution_mm,
        surfaces: model.faces.len(),
        entity_counts: model
            .info
            .entity_counts
            .iter()
            .map(|(k, v)| (k.to_string(), *v))
            .collect(),
        build_direction: orientation.up.to_array(),
        bbox: oriented.bbox().into(),
        surface_list: model
            .faces
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let (p, q) = f.surface.degree();
                let (nu, nv) = f.surface.control_count();
                SurfaceJson {
                    index: i,
                    entity_type: f.origin.entity_type,
                    de: f.origin.de,
                    surface_type: f.origin.surface_type,
                    surface_de: f.origin.surface_de,
                    degree: [p, q],
                    control_net: [nu, nv],
                    rational: f.surface.is_rational(),
                    trimmed: f.is_trimmed(),
                    holes: f.holes.len(),
                    trim_loops: f
                        .outer
                        .iter()
                        .chain(&f.holes)
                        .filter_map(|l| l.check)
                        .map(|c| TrimLoopJson {
                            source: c.source.name(),
                            deviation_mm: c.deviation,
                            model_on_surface: c.model_on_surface,
                        })
                        .collect(),
                }
            })
            .collect(),
        gaps: GapsJson {
            edges: gaps.edges.len(),
            free_edges: gaps.free_edges,
            search_radius_mm: gaps.search_radius,
            largest_mm: largest.map(|g| g.gap),
            largest_at: largest.map(|g| g.at.to_array()),
            largest_face: largest.map(|g| g.face),
            largest_face_de: largest.map(|g| model.faces[g.face].origin.de),
            p50_mm: gaps.quantile(0.5),
            p90_mm: gaps.quantile(0.9),
            p99_mm: gaps.quantile(0.99),
            histogram: gaps
                .histogram()
                .into_iter()
                .map(|(upto_mm, edges)| HistogramJson { upto_mm, edges })
                .collect(),
            join_tolerance_mm: options.join_tolerance,
            resolution_mm: model.info.resolution_mm,
        },
        warnings: model.info.warnings.clone(),
    }
}

fn info(a: &InfoArgs) -> Result<()> {
    let model = files::load(&a.model.source(), &a.model.read_options()?)?;
    let j = info_json(&model, a.orient.orientation()?);
    if a.json {
        out!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(());
    }
    out!("model       {}", j.source);
    out!("units       {} (x{} to mm)", j.units, j.scale_to_mm);
    let counts: Vec<String> = j
        .entity_counts
        .iter()
        .map(|(t, n)| format!("{t}: {n}"))
        .collect();
    out!("entities    {}", counts.join(", "));
    out!("surfaces    {}", j.surfaces);
    let g = &j.gaps;
    match g.largest_mm {
        Some(w) => out!(
            "gaps        {} edges met, widest {:.3e} mm (face DE {}), median {:.3e}, 90% {:.3e}; {} free edges; join tolerance {:.3e} mm (file resolution {:.3e})",
            g.edges,
            w,
            g.largest_face_de.unwrap_or(0),
            g.p50_mm.unwrap_or(0.0),
            g.p90_mm.unwrap_or(0.0),
            g.free_edges,
            g.join_tolerance_mm,
            g.resolution_mm
        ),
        None => out!(
            "gaps        no edge meets another; {} free edges; join tolerance {:.3e} mm",
            g.free_edges, g.join_tolerance_mm
        ),
    }
    let d = j.build_direction;
    out!(
        "build dir   model ({:.6}, {:.6}, {:.6}) is +z",
        d[0],
        d[1],
        d[2]
    );
    let (lo, hi) = (j.bbox.min, j.bbox.max);
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        out!(
            "bbox {name}      {:>12.6} .. {:>12.6} mm   (size {:.6})",
            lo[k] + 0.0,
            hi[k] + 0.0,
            hi[k] - lo[k]
        );
    }
    out!("");
    out!(
        "{:>4}  {:>6} {:>6}  {:>7} {:>6}  {:>6}  {:>9}  {:>8}  {:>7}",
        "#",
        "entity",
        "DE",
        "surface",
        "DE",
        "degree",
        "net",
        "rational",
        "trimmed"
    );
    for s in &j.surface_list {
        out!(
            "{:>4}  {:>6} {:>6}  {:>7} {:>6}  {:>6}  {:>9}  {:>8}  {:>7}",
            s.index,
            s.entity_type,
            s.de,
            s.surface_type,
            s.surface_de,
            format!("{}x{}", s.degree[0], s.degree[1]),
            format!("{}x{}", s.control_net[0], s.control_net[1]),
            if s.rational { "yes" } else { "no" },
            if s.trimmed {
                format!(
                    "yes{}",
                    if s.holes > 0 {
                        format!("+{}h", s.holes)
                    } else {
                        String::new()
                    }
                )
            } else {
                "no".into()
            },
        );
    }
    if !j.warnings.is_empty() {
        out!("");
        for w in &j.warnings {
            out!("warning: {w}");
        }
    }
    Ok(())
}

fn write_sample(a: &SampleArgs) -> Result<()> {
    let model = files::load(&ModelSource::Sample(a.name.clone()), &Default::default())?;
    let name = a
        .output
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let text = trusurf_iges::writer::write_model(&model, &name)?;
    files::write_atomic(&a.output, text.as_bytes())?;
    eprintln!(
        "wrote {} ({} surfaces)",
        a.output.display(),
        model.faces.len()
    );
    Ok(())
}

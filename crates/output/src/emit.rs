//! Everything that goes to the shop floor, into one folder: the plan
//! (JSON), one NC program per layer and their index, the layered part as
//! built (STL), a cutting drawing per layer, the error plots and
//! `report.html`. Every file is made before the first is written, and each
//! is written atomically (temporary file, then rename): an error leaves no
//! half-written output.

use std::path::{Path, PathBuf};

use trusurf_slicer::{CutLayer, Plan};

use crate::drawing::{layer_drawing, DrawingFrame};
use crate::machine::MachineProfile;
use crate::nc::{index_json, program, NcJob};
use crate::report::{report_html, ReportInput};
use crate::{layered_part, plot_plan, PlotError};

/// What [`emit`] writes from.
pub struct EmitInput<'a> {
    /// The plan, verified or not.
    pub plan: &'a Plan,
    /// Its layers as cut (`trusurf_slicer::Planner::cut`).
    pub cut: &'a [CutLayer],
    /// The plan as JSON (written as `plan.json`).
    pub plan_json: &'a str,
    /// The settings shown in the report.
    pub settings: &'a serde_json::Value,
    /// The machine the programs are for.
    pub machine: &'a MachineProfile,
    /// The model's name.
    pub model_name: &'a str,
    /// The tolerance (mm).
    pub tolerance: f64,
    /// Title of the plots and the report.
    pub title: &'a str,
}

/// What can go wrong emitting.
#[derive(Debug, thiserror::Error)]
pub enum EmitError {
    /// A folder or file cannot be written.
    #[error("{path}: {source}")]
    Write {
        /// The path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A plot cannot be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The plan and its cut layers disagree.
    #[error("the plan has {plan} layers but {cut} were cut")]
    Mismatch {
        /// Layers in the plan.
        plan: usize,
        /// Layers cut.
        cut: usize,
    },
}

/// What [`emit`] wrote.
#[derive(Debug)]
pub struct Emitted {
    /// The files written, relative to the folder.
    pub files: Vec<PathBuf>,
    /// The layers (index, largest taper in degrees) whose programs tilt
    /// further than the machine reaches: they cannot be cut as written.
    pub beyond_taper: Vec<(usize, f64)>,
}

/// What one output file holds.
enum Content<'a> {
    /// Its bytes.
    Bytes(&'a [u8]),
    /// The layered part's mesh, written as binary STL.
    Stl(&'a crate::Mesh),
}

/// Writes every output of `input` into `dir` (made if missing); returns
/// the files written, relative to `dir`, and the programs the machine
/// cannot cut as written.
pub fn emit(dir: &Path, input: &EmitInput<'_>) -> Result<Emitted, EmitError> {
    let plan = input.plan;
    if plan.layers.len() != input.cut.len() {
        return Err(EmitError::Mismatch {
            plan: plan.layers.len(),
            cut: input.cut.len(),
        });
    }
    let frame = DrawingFrame::of(input.cut);
    let job = NcJob::new(
        input.machine,
        input.model_name,
        frame.min,
        plan.layers.len(),
    );
    let programs: Vec<_> = plan
        .layers
        .iter()
        .zip(input.cut)
        .map(|(l, c)| program(&job, l, c))
        .collect();
    let drawings: Vec<String> = plan
        .layers
        .iter()
        .zip(input.cut)
        .map(|(l, c)| layer_drawing(&frame, l, c))
        .collect();
    let plot_svg = crate::plot::plot_svg(plan, input.tolerance, input.title)?;
    let mesh = layered_part(input.cut);

    // Every file's content by reference (nothing copied), the mesh
    // streamed into its file.
    let nc_index = index_json(&job, &plan.layers, &programs);
    let mut files: Vec<(PathBuf, Content<'_>)> = vec![
        (
            "plan.json".into(),
            Content::Bytes(input.plan_json.as_bytes()),
        ),
        ("part.stl".into(), Content::Stl(&mesh)),
        ("errors.svg".into(), Content::Bytes(plot_svg.as_bytes())),
        (
            Path::new("nc").join("index.json"),
            Content::Bytes(nc_index.as_bytes()),
        ),
    ];
    for p in &programs {
        files.push((
            Path::new("nc").join(&p.file),
            Content::Bytes(p.text.as_bytes()),
        ));
    }
    let drawing_names: Vec<String> = (0..drawings.len())
        .map(|k| format!("{}.svg", job.layer_stem(k)))
        .collect();
    for (name, d) in drawing_names.iter().zip(&drawings) {
        files.push((
            Path::new("drawings").join(name),
            Content::Bytes(d.as_bytes()),
        ));
    }
    let png = PathBuf::from("errors.png");
    let listed: Vec<String> = files
        .iter()
        .map(|(p, _)| p.display().to_string())
        .chain([png.display().to_string()])
        .filter(|f| !f.starts_with("drawings"))
        .chain([format!("drawings/ ({} SVG drawings)", drawings.len())])
        .collect();
    let report = report_html(&ReportInput {
        title: input.title,
        settings: input.settings,
        plan,
        tolerance: input.tolerance,
        plot_svg: &plot_svg,
        drawings: &drawings,
        programs: &programs,
        files: &listed,
    });
    files.push(("report.html".into(), Content::Bytes(report.as_bytes())));

    let write_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| EmitError::Write { path, source }
    };
    for sub in ["", "nc", "drawings"] {
        let d = dir.join(sub);
        std::fs::create_dir_all(&d).map_err(write_err(&d))?;
    }
    let mut written = Vec::with_capacity(files.len() + 1);
    for (rel, content) in &files {
        let path = dir.join(rel);
        match content {
            Content::Bytes(bytes) => crate::files::write_atomic(&path, bytes),
            Content::Stl(mesh) => mesh.write_stl(&path, input.model_name),
        }
        .map_err(write_err(&path))?;
        written.push(rel.clone());
    }
    plot_plan(plan, input.tolerance, input.title, &dir.join(&png))?;
    written.push(png);
    Ok(Emitted {
        files: written,
        beyond_taper: programs
            .iter()
            .filter(|p| !p.machine_reaches)
            .map(|p| (p.layer, p.max_taper))
            .collect(),
    })
}

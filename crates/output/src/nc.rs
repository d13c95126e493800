//! NC programs, one per layer: 4-axis XYUV G-code (hot-wire towers,
//! wire-EDM guides: each ruling extended to the machine's two planes, both
//! ends synchronised point for point) and 5-axis APT cutter location data
//! (`GOTO/x,y,z,i,j,k`, the unit tool axis along the ruling).
//!
//! Every path point is a ruling of the layer as cut (placed, crossings
//! merged), moved out along the surface normal by the machine's kerf or
//! tool radius. Each loop is cut from a lead-in along its outward normal,
//! round every ruling and back to the first, and out along the same lead.

use std::fmt::Write;

use glam::{DVec2, DVec3};
use serde::Serialize;
use trusurf_slicer::exact::LayerRulings;
use trusurf_slicer::{CutLayer, Layer};

use crate::machine::{MachineKind, MachineProfile};

/// Decimals of a coordinate in a program (mm): a ruling is reconstructed
/// from the program to within a micrometre.
pub const COORDINATE_DECIMALS: usize = 6;
/// Decimals of a tool axis component (CL): 1e-10 over a metre-long ruling
/// is still 1e-7 mm.
pub const AXIS_DECIMALS: usize = 10;
/// Shortest move used for an inverse-time feed (mm): two rulings at the
/// same place still get a finite `F`.
pub const SHORTEST_MOVE: f64 = 1e-6;

/// What every program of one plan shares.
#[derive(Clone, Debug)]
pub struct NcJob<'a> {
    /// The machine.
    pub profile: &'a MachineProfile,
    /// The model, for the headers.
    pub model_name: &'a str,
    /// Machine X/Y = model x/y + this (from the profile's origin and the
    /// part's lowest x and y).
    pub offset: DVec2,
    /// Layers in the plan.
    pub layers_total: usize,
}

impl<'a> NcJob<'a> {
    /// The job for a part whose lowest model x and y are `part_min`.
    pub fn new(
        profile: &'a MachineProfile,
        model_name: &'a str,
        part_min: DVec2,
        layers_total: usize,
    ) -> Self {
        Self {
            profile,
            model_name,
            offset: DVec2::from_array(profile.origin) - part_min,
            layers_total,
        }
    }

    /// The name every file of layer `index` shares (`layer_001`; layers
    /// counted from 1, as many digits as the plan needs, at least 3).
    pub fn layer_stem(&self, index: usize) -> String {
        let digits = self.layers_total.max(1).to_string().len().max(3);
        format!("layer_{:0digits$}", index + 1)
    }

    /// The program file name of layer `index`.
    pub fn file_name(&self, index: usize) -> String {
        let ext = match self.profile.kind {
            MachineKind::Xyuv => "nc",
            MachineKind::Cl => "cl",
        };
        format!("{}.{ext}", self.layer_stem(index))
    }
}

/// One layer's program.
#[derive(Clone, Debug, Serialize)]
pub struct NcProgram {
    /// The layer (0 at the bottom).
    pub layer: usize,
    /// File name.
    pub file: String,
    /// Rulings cut.
    pub rulings: usize,
    /// Loops cut.
    pub loops: usize,
    /// Path length at the sheet's bottom face (mm).
    pub cut_length: f64,
    /// The largest angle between a ruling and the layer axis (degrees):
    /// the taper the machine must reach ([`largest_taper`]).
    pub max_taper: f64,
    /// Whether the machine reaches it (its profile's `max_taper`).
    pub machine_reaches: bool,
    /// The program text.
    #[serde(skip)]
    pub text: String,
}

/// A ruling as the machine follows it: a point on the line at the layer's
/// bottom plane and its unit direction (up).
#[derive(Clone, Copy, Debug)]
struct PathLine {
    at_bottom: DVec3,
    axis: DVec3,
    /// Unit horizontal outward direction, for the leads.
    outward: DVec3,
}

impl PathLine {
    fn at(&self, z: f64) -> DVec3 {
        self.at_bottom + self.axis * ((z - self.at_bottom.z) / self.axis.z)
    }
    fn shifted(&self, d: f64) -> Self {
        Self {
            at_bottom: self.at_bottom + self.outward * d,
            ..*self
        }
    }
}

/// The path lines of each loop of `r` (kerf `kerf` out along the normal).
fn path_lines(r: &LayerRulings, kerf: f64) -> Vec<Vec<PathLine>> {
    r.loops
        .iter()
        .enumerate()
        .map(|(li, l)| {
            (0..l.len())
                .filter_map(|k| {
                    let g = &l[k];
                    let (b, t) = r.ends(li, k)?;
                    let axis = (t - b).normalize_or_zero();
                    // The kerf moves the line along the normal, which is
                    // square to the ruling: the line stays parallel.
                    let n = (g.normal - axis * g.normal.dot(axis)).normalize_or_zero();
                    let line = PathLine {
                        at_bottom: b + n * kerf,
                        axis,
                        outward: LayerRulings::shift_direction(g),
                    };
                    Some(PathLine {
                        at_bottom: line.at(r.z_bottom),
                        ..line
                    })
                })
                .collect()
        })
        .collect()
}

/// The largest angle (degrees) between a ruling of `r` and the layer axis:
/// the taper (a wire's, a tool axis's) a machine must reach to cut the
/// layer. Near a dome's top or a nearly flat face the rulings follow the
/// surface's slope and lie almost flat.
pub fn largest_taper(r: &LayerRulings) -> f64 {
    r.tilts().fold(0.0, f64::max).to_degrees()
}

/// Text safe inside a G-code comment (no parentheses) or an APT line.
fn clean(s: &str) -> String {
    s.chars()
        .map(|c| {
            if matches!(c, '(' | ')' | '$' | '\n' | '\r') {
                ' '
            } else {
                c
            }
        })
        .collect()
}

/// The program of `layer`, cut as `cut`.
pub fn program(job: &NcJob<'_>, layer: &Layer, cut: &CutLayer) -> NcProgram {
    let p = job.profile;
    let r = &cut.rulings;
    let loops = path_lines(r, p.kerf);
    let rulings = loops.iter().map(Vec::len).sum();
    let cut_length = loops
        .iter()
        .map(|l| {
            (0..l.len())
                .map(|k| (l[(k + 1) % l.len()].at_bottom - l[k].at_bottom).length())
                .sum::<f64>()
        })
        .sum();
    let sheet = layer
        .sheet
        .as_deref()
        .map_or("made to measure".into(), clean);
    let title = format!(
        "trusurf layer {} of {}: z {:.4} to {:.4} mm, sheet {}, thickness {:.4} mm",
        layer.index + 1,
        job.layers_total,
        r.z_bottom,
        r.z_top,
        sheet,
        layer.thickness
    );
    let max_taper = largest_taper(r);
    let machine_reaches = p.reaches_taper(max_taper);
    let text = match p.kind {
        MachineKind::Xyuv => xyuv(job, &title, max_taper, r, &loops),
        MachineKind::Cl => cl(job, &title, max_taper, layer, r, &loops),
    };
    NcProgram {
        layer: layer.index,
        file: job.file_name(layer.index),
        rulings,
        loops: loops.len(),
        cut_length,
        max_taper,
        machine_reaches,
        text,
    }
}

fn loop_label(k: usize, n: usize, l: &[PathLine], r: &LayerRulings) -> String {
    let area: f64 = (0..l.len())
        .map(|i| {
            let (a, b) = (l[i].at(r.z_bottom), l[(i + 1) % l.len()].at(r.z_bottom));
            a.x * b.y - b.x * a.y
        })
        .sum();
    format!(
        "loop {} of {n}: {}, {} rulings",
        k + 1,
        if area >= 0.0 { "outer" } else { "hole" },
        l.len()
    )
}

/// The first comment lines of every program: the layer's title, the model
/// and the machine (cleaned of what a comment cannot hold), and the
/// layer's largest taper `taper` against what the machine reaches.
fn identity(job: &NcJob<'_>, title: &str, taper: f64) -> [String; 3] {
    let p = job.profile;
    let taper = match p.max_taper {
        Some(m) if !p.reaches_taper(taper) => format!(
            "WARNING: rulings tilt up to {taper:.3} deg from the layer axis, this machine reaches {m} deg: the layer cannot be cut as programmed"
        ),
        Some(m) => format!("rulings tilt up to {taper:.3} deg from the layer axis; the machine reaches {m} deg"),
        None => format!("rulings tilt up to {taper:.3} deg from the layer axis"),
    };
    [
        clean(title),
        format!(
            "model {}; machine {}: {}",
            clean(job.model_name),
            clean(&p.name),
            clean(&p.description)
        ),
        taper,
    ]
}

fn xyuv(
    job: &NcJob<'_>,
    title: &str,
    taper: f64,
    r: &LayerRulings,
    loops: &[Vec<PathLine>],
) -> String {
    let p = job.profile;
    let (Some(xy), Some(uv)) = (p.xy_plane, p.uv_plane) else {
        return String::new();
    };
    let (za, zb) = (
        xy.height(r.z_bottom, r.z_top),
        uv.height(r.z_bottom, r.z_top),
    );
    let o = job.offset;
    let d = COORDINATE_DECIMALS;
    let mut s = String::new();
    for line in identity(job, title, taper) {
        let _ = writeln!(s, "({line})");
    }
    let _ = writeln!(s, "(units mm; the layer axis z is the wire's axis)");
    let _ = writeln!(
        s,
        "(PLANES: XY z = {za:.d$}, UV z = {zb:.d$}; sheet z {:.d$} to {:.d$})",
        r.z_bottom, r.z_top
    );
    let _ = writeln!(
        s,
        "(MODEL TO MACHINE: X = x + {:.d$}, Y = y + {:.d$}, U = x + {:.d$}, V = y + {:.d$})",
        o.x, o.y, o.x, o.y
    );
    let _ = writeln!(
        s,
        "(kerf {:.4} mm per side, out along the surface normal; lead {:.3} mm; clearance {:.3} mm)",
        p.kerf, p.lead, p.clearance
    );
    let _ = writeln!(s, "G21 G90 {}", if p.inverse_time { "G93" } else { "G94" });
    let point = |l: &PathLine| {
        let (a, b) = (l.at(za), l.at(zb));
        [a.x + o.x, a.y + o.y, b.x + o.x, b.y + o.y]
    };
    let mut first_feed = true;
    let mut feed_to = |s: &mut String, q: [f64; 4], last: &mut Option<[f64; 4]>| {
        let f = if p.inverse_time {
            let len = last.map_or(SHORTEST_MOVE, |l| {
                DVec2::new(q[0] - l[0], q[1] - l[1])
                    .length()
                    .max(DVec2::new(q[2] - l[2], q[3] - l[3]).length())
            });
            format!(" F{:.4}", p.feed / len.max(SHORTEST_MOVE))
        } else if first_feed {
            format!(" F{:.3}", p.feed)
        } else {
            String::new()
        };
        first_feed = false;
        let _ = writeln!(
            s,
            "G1 X{:.d$} Y{:.d$} U{:.d$} V{:.d$}{f}",
            q[0], q[1], q[2], q[3]
        );
        *last = Some(q);
    };
    let n = loops.len();
    for (k, l) in loops.iter().enumerate() {
        let Some(start) = l.first() else { continue };
        let lead = start.shifted(p.lead);
        let safe = start.shifted(p.lead + p.clearance);
        let _ = writeln!(s, "({})", loop_label(k, n, l, r));
        let q = point(&safe);
        let _ = writeln!(
            s,
            "G0 X{:.d$} Y{:.d$} U{:.d$} V{:.d$}",
            q[0], q[1], q[2], q[3]
        );
        let mut last = Some(q);
        if !p.power_on.is_empty() {
            let _ = writeln!(s, "{}", p.power_on);
        }
        if p.dwell > 0.0 {
            let _ = writeln!(s, "G4 P{:.3}", p.dwell);
        }
        feed_to(&mut s, point(&lead), &mut last);
        let _ = writeln!(s, "(rulings {} from here)", k + 1);
        for line in l.iter().chain(std::iter::once(start)) {
            feed_to(&mut s, point(line), &mut last);
        }
        let _ = writeln!(s, "(loop {} closed)", k + 1);
        feed_to(&mut s, point(&lead), &mut last);
        if !p.power_off.is_empty() {
            let _ = writeln!(s, "{}", p.power_off);
        }
        let q = point(&safe);
        let _ = writeln!(
            s,
            "G0 X{:.d$} Y{:.d$} U{:.d$} V{:.d$}",
            q[0], q[1], q[2], q[3]
        );
    }
    let _ = writeln!(s, "M30");
    s
}

fn cl(
    job: &NcJob<'_>,
    title: &str,
    taper: f64,
    layer: &Layer,
    r: &LayerRulings,
    loops: &[Vec<PathLine>],
) -> String {
    let p = job.profile;
    let o = job.offset.extend(0.0);
    let (d, a) = (COORDINATE_DECIMALS, AXIS_DECIMALS);
    let mut s = String::new();
    for line in identity(job, title, taper) {
        let _ = writeln!(s, "$$ {line}");
    }
    let _ = writeln!(
        s,
        "$$ units mm; MODEL TO MACHINE: X = x + {:.d$}, Y = y + {:.d$}, Z = z",
        o.x, o.y
    );
    let _ = writeln!(
        s,
        "$$ tool tip {:.4} mm below the sheet's bottom face along the axis; tool radius {:.4} mm, out along the surface normal",
        p.tip_below, p.kerf
    );
    let _ = writeln!(s, "PARTNO/LAYER {}", layer.index + 1);
    let _ = writeln!(s, "UNITS/MM");
    let _ = writeln!(s, "MULTAX/ON");
    if p.kerf > 0.0 {
        let _ = writeln!(s, "CUTTER/{:.4}", 2.0 * p.kerf);
    }
    let goto = |s: &mut String, l: &PathLine| {
        let tip = l.at(r.z_bottom) - l.axis * p.tip_below + o;
        let _ = writeln!(
            s,
            "GOTO/{:.d$},{:.d$},{:.d$},{:.a$},{:.a$},{:.a$}",
            tip.x, tip.y, tip.z, l.axis.x, l.axis.y, l.axis.z
        );
    };
    let n = loops.len();
    for (k, l) in loops.iter().enumerate() {
        let Some(start) = l.first() else { continue };
        let lead = start.shifted(p.lead);
        let safe = start.shifted(p.lead + p.clearance);
        let _ = writeln!(s, "$$ {}", loop_label(k, n, l, r));
        let _ = writeln!(s, "RAPID");
        goto(&mut s, &safe);
        let _ = writeln!(s, "FEDRAT/MMPM,{:.3}", p.feed);
        goto(&mut s, &lead);
        let _ = writeln!(s, "$$ rulings {} from here", k + 1);
        for line in l.iter().chain(std::iter::once(start)) {
            goto(&mut s, line);
        }
        let _ = writeln!(s, "$$ loop {} closed", k + 1);
        goto(&mut s, &lead);
        let _ = writeln!(s, "RAPID");
        goto(&mut s, &safe);
    }
    let _ = writeln!(s, "END");
    let _ = writeln!(s, "FINI");
    s
}

/// The index of all programs (JSON): the machine, and per layer its file,
/// heights, sheet, loops, rulings, cut length, largest taper and whether
/// the machine reaches it.
pub fn index_json(job: &NcJob<'_>, layers: &[Layer], programs: &[NcProgram]) -> String {
    #[derive(Serialize)]
    struct Entry<'a> {
        layer: usize,
        file: &'a str,
        z_bottom: f64,
        z_top: f64,
        thickness: f64,
        sheet: Option<&'a str>,
        loops: usize,
        rulings: usize,
        cut_length: f64,
        max_taper_deg: f64,
        machine_reaches: bool,
    }
    #[derive(Serialize)]
    struct Index<'a> {
        machine: &'a MachineProfile,
        model: &'a str,
        model_to_machine: [f64; 2],
        programs: Vec<Entry<'a>>,
    }
    let programs = layers
        .iter()
        .zip(programs)
        .map(|(l, p)| Entry {
            layer: l.index,
            file: &p.file,
            z_bottom: l.z_bottom,
            z_top: l.z_top,
            thickness: l.thickness,
            sheet: l.sheet.as_deref(),
            loops: p.loops,
            rulings: p.rulings,
            cut_length: p.cut_length,
            max_taper_deg: p.max_taper,
            machine_reaches: p.machine_reaches,
        })
        .collect();
    serde_json::to_string_pretty(&Index {
        machine: job.profile,
        model: job.model_name,
        model_to_machine: job.offset.to_array(),
        programs,
    })
    .unwrap_or_default()
}

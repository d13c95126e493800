//! From directory entries and parameter data to exact NURBS faces.

use std::collections::{BTreeMap, BTreeSet, HashSet};

use trusurf_geometry::glam::{DAffine3, DMat3, DVec3};
use trusurf_geometry::{
    AnalyticSurface, Face, FaceOrigin, Frame, NurbsCurve, NurbsSurface, SurfaceSpec, TrimLoop,
    TrimPreference,
};

use crate::directory::DirEntry;
use crate::error::{Ctx, EntityRef, IgesError};
use crate::global::Global;
use crate::params::{parse_int, parse_real, tokenize, Joined, Token};
use crate::records::{field, Record, PARAM_COLUMNS};

/// Deepest chain of pointers followed (124 chains, composite curves,
/// groups, subfigures) before the file is taken as cyclic.
pub const MAX_POINTER_DEPTH: usize = 64;

/// Valid IGES curves trusurf does not read yet: a face trimmed by one is
/// used without that loop, with a warning.
const UNSUPPORTED_CURVES: &[u32] = &[130];
/// Valid IGES surfaces trusurf does not read yet: a face on one is skipped
/// with a warning.
const UNSUPPORTED_SURFACES: &[u32] = &[114];

/// Samples per polynomial piece of a boundary curve when an unbounded
/// analytic surface is sized to cover it.
pub const BOUNDARY_SAMPLES_PER_SPAN: usize = 16;

/// The parameters of one entity, with typed access that reports the
/// entity and line on failure.
pub(crate) struct Params<'a> {
    pub dir: &'a DirEntry,
    pub toks: Vec<Token>,
    ctx: Ctx<'a>,
}

impl Params<'_> {
    fn eref(&self) -> Option<EntityRef> {
        Some(self.dir.entity_ref())
    }
    fn line(&self, i: usize) -> usize {
        self.toks
            .get(i)
            .or(self.toks.last())
            .map_or(self.dir.line, |t| t.line)
    }
    pub fn err(&self, i: usize, msg: impl Into<String>) -> IgesError {
        self.ctx.err(self.line(i), self.eref(), msg)
    }
    fn tok(&self, i: usize) -> Result<&Token, IgesError> {
        self.toks.get(i).ok_or_else(|| {
            self.err(
                i,
                format!(
                    "parameter {i} is missing (only {} given)",
                    self.toks.len().saturating_sub(1)
                ),
            )
        })
    }
    /// Real parameter `i` (1-based after the entity type).
    pub fn real(&self, i: usize) -> Result<f64, IgesError> {
        let t = self.tok(i)?;
        parse_real(&t.text).ok_or_else(|| {
            self.err(
                i,
                format!("parameter {i}: {:?} is not a finite number", t.text),
            )
        })
    }
    /// Real parameter `i`, or `default` when absent or blank.
    pub fn real_or(&self, i: usize, default: f64) -> Result<f64, IgesError> {
        match self.toks.get(i) {
            None => Ok(default),
            Some(t) if t.text.is_empty() => Ok(default),
            Some(_) => self.real(i),
        }
    }
    /// Integer parameter `i`.
    pub fn int(&self, i: usize) -> Result<i64, IgesError> {
        let t = self.tok(i)?;
        parse_int(&t.text)
            .ok_or_else(|| self.err(i, format!("parameter {i}: {:?} is not an integer", t.text)))
    }
    /// Integer parameter `i`, or `default` when absent.
    pub fn int_or(&self, i: usize, default: i64) -> Result<i64, IgesError> {
        if i >= self.toks.len() {
            Ok(default)
        } else {
            self.int(i)
        }
    }
    /// A pointer (DE number; 0 = none). Negative pointers (used by some
    /// writers to mean "the definition") are taken by absolute value.
    pub fn ptr(&self, i: usize) -> Result<usize, IgesError> {
        let v = self.int(i)?;
        Ok(v.unsigned_abs() as usize)
    }
    /// A count that the remaining parameters must be able to hold:
    /// `count * per_item` more parameters must follow parameter `i`.
    pub fn count(&self, i: usize, per_item: usize) -> Result<usize, IgesError> {
        let v = self.int(i)?;
        if v < 0 {
            return Err(self.err(i, format!("parameter {i}: count {v} is negative")));
        }
        let have = self.toks.len().saturating_sub(i + 1);
        let need = (v as u128) * per_item as u128;
        if need > have as u128 {
            return Err(self.err(
                i,
                format!("parameter {i}: count {v} needs {need} more parameters, only {have} given"),
            ));
        }
        Ok(v as usize)
    }
    pub fn point(&self, i: usize) -> Result<DVec3, IgesError> {
        Ok(DVec3::new(
            self.real(i)?,
            self.real(i + 1)?,
            self.real(i + 2)?,
        ))
    }
}

/// Whether curve coordinates are in model space (scaled to mm) or in a
/// surface's parameter space (left alone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Space {
    Model,
    Param,
}

/// A surface entity read from the file.
enum Base {
    /// A NURBS surface whose parameterisation is the file's own, so
    /// parameter-space trimming curves apply directly.
    Native(NurbsSurface),
    /// An exact NURBS conversion whose parameterisation differs from the
    /// entity's (revolved, ruled, tabulated): trim in model space.
    Converted(NurbsSurface),
    /// An unbounded analytic surface: its patch is sized from the face's
    /// boundary.
    Unbounded(AnalyticSurface),
}

/// The curves of one trimming loop as the file gives them.
struct LoopCurves {
    uv: Vec<NurbsCurve>,
    model: Vec<NurbsCurve>,
    preference: TrimPreference,
}

impl LoopCurves {
    fn is_given(&self) -> bool {
        !self.uv.is_empty() || !self.model.is_empty()
    }
}

/// Largest distance between the two forms of a trimming loop at which they
/// agree, in resolutions of the file...
pub const TRIM_AGREEMENT_RESOLUTIONS: f64 = 10.0;
/// ... and at least this fraction of the surface's size.
pub const TRIM_AGREEMENT_RELATIVE: f64 = 1e-6;
/// A trimming loop whose curves' ends are further apart than this (mm), or
/// than ten file resolutions, is reported as not closing (the sections'
/// default join tolerance).
pub const TRIM_LOOP_GAP: f64 = 1e-3;

pub(crate) struct Reader<'a> {
    ctx: Ctx<'a>,
    global: Global,
    dir: &'a [DirEntry],
    plines: Vec<Record<'a>>,
    to_mm: f64,
    pub warnings: Vec<String>,
    /// Entities whose directory entry claims more parameter lines than
    /// their parameter data has (the data ends at its record delimiter).
    overlong_param_counts: std::cell::RefCell<BTreeSet<usize>>,
}

fn type_name(t: u32) -> &'static str {
    match t {
        100 => "circular arc",
        102 => "composite curve",
        104 => "conic arc",
        106 => "copious data",
        108 => "plane",
        110 => "line",
        112 => "parametric spline curve",
        114 => "parametric spline surface",
        116 => "point",
        118 => "ruled surface",
        120 => "surface of revolution",
        122 => "tabulated cylinder",
        123 => "direction",
        124 => "transformation matrix",
        126 => "rational B-spline curve",
        128 => "rational B-spline surface",
        130 => "offset curve",
        140 => "offset surface",
        141 => "boundary",
        142 => "curve on a parametric surface",
        143 => "bounded surface",
        144 => "trimmed surface",
        186 => "manifold solid B-rep object",
        190 => "plane surface",
        192 => "right circular cylindrical surface",
        194 => "right circular conical surface",
        196 => "spherical surface",
        198 => "toroidal surface",
        308 => "subfigure definition",
        314 => "color definition",
        402 => "associativity instance",
        406 => "property",
        408 => "singular subfigure instance",
        502 => "vertex list",
        504 => "edge list",
        508 => "loop",
        510 => "face",
        514 => "shell",
        _ => "entity",
    }
}

impl<'a> Reader<'a> {
    pub fn new(ctx: Ctx<'a>, global: Global, dir: &'a [DirEntry], plines: Vec<Record<'a>>) -> Self {
        let to_mm = global.unit_mm / global.model_scale;
        let warnings = global.warnings.clone();
        Self {
            ctx,
            global,
            dir,
            plines,
            to_mm,
            warnings,
            overlong_param_counts: Default::default(),
        }
    }

    pub fn to_mm(&self) -> f64 {
        self.to_mm
    }

    /// Agreement tolerance (mm) of the two forms of a loop on `surface`.
    fn trim_agreement(&self, surface: &NurbsSurface) -> f64 {
        let size = surface.control_bbox().size().length();
        (TRIM_AGREEMENT_RESOLUTIONS * self.global.resolution * self.to_mm)
            .max(TRIM_AGREEMENT_RELATIVE * size)
    }

    pub fn entity_counts(&self) -> BTreeMap<u32, usize> {
        let mut m = BTreeMap::new();
        for d in self.dir {
            *m.entry(d.entity_type).or_insert(0) += 1;
        }
        m
    }

    fn entry(&self, de: usize, from: &DirEntry) -> Result<&'a DirEntry, IgesError> {
        let ok = de % 2 == 1 && (de - 1) / 2 < self.dir.len();
        if !ok {
            return Err(self.ctx.err(
                from.line,
                Some(from.entity_ref()),
                format!(
                    "points to directory entry {de}, which does not exist ({} entries)",
                    self.dir.len()
                ),
            ));
        }
        Ok(&self.dir[(de - 1) / 2])
    }

    /// The parameters of an entity (checks the back pointers).
    fn params(&self, d: &'a DirEntry) -> Result<Params<'a>, IgesError> {
        let ctx = self.ctx.clone();
        let eref = Some(d.entity_ref());
        if d.param_start == 0 || d.param_start > self.plines.len() {
            return Err(ctx.err(
                d.line,
                eref,
                format!(
                    "parameter data pointer {} is outside the P section ({} lines)",
                    d.param_start,
                    self.plines.len()
                ),
            ));
        }
        let n = d.param_lines.max(1);
        let end = (d.param_start - 1).saturating_add(n).min(self.plines.len());
        let mut j = Joined::new();
        for r in &self.plines[d.param_start - 1..end] {
            let back = String::from_utf8_lossy(field(r.data, 65, 72))
                .trim()
                .to_string();
            if !back.is_empty() && back.parse::<usize>().ok() != Some(d.de) {
                // A directory entry that counts too many lines: the data
                // already ended at its record delimiter.
                if j.bytes.contains(&self.global.record_delim) {
                    self.overlong_param_counts.borrow_mut().insert(d.de);
                    break;
                }
                return Err(ctx.err(
                    r.line,
                    eref,
                    format!("parameter line belongs to DE {back}, not to this entity"),
                ));
            }
            j.push(r.line, r.data, PARAM_COLUMNS);
        }
        let toks = tokenize(
            &j,
            self.global.param_delim,
            self.global.record_delim,
            &ctx,
            eref,
        )?;
        let p = Params { dir: d, toks, ctx };
        let t = p.int(0)?;
        if t != d.entity_type as i64 {
            return Err(p.err(
                0,
                format!(
                    "parameter data is for entity type {t}, the directory says {}",
                    d.entity_type
                ),
            ));
        }
        Ok(p)
    }

    fn expect_type(
        &self,
        d: &DirEntry,
        from: &DirEntry,
        types: &[u32],
        what: &str,
    ) -> Result<(), IgesError> {
        if types.contains(&d.entity_type) {
            Ok(())
        } else {
            Err(self.ctx.err(
                from.line,
                Some(from.entity_ref()),
                format!(
                    "points to DE {} of type {} ({}), expected {what}",
                    d.de,
                    d.entity_type,
                    type_name(d.entity_type)
                ),
            ))
        }
    }

    /// The full transformation chain of an entity's transform pointer, in
    /// file units.
    fn transform_chain(&self, d: &'a DirEntry) -> Result<DAffine3, IgesError> {
        let mut m = DAffine3::IDENTITY;
        let mut seen = HashSet::new();
        let mut cur = d;
        while cur.transform != 0 {
            let t = self.entry(cur.transform, cur)?;
            self.expect_type(t, cur, &[124], "a transformation matrix (124)")?;
            if !seen.insert(t.de) || seen.len() > MAX_POINTER_DEPTH {
                return Err(self.ctx.err(
                    t.line,
                    Some(t.entity_ref()),
                    "cyclic chain of transformation matrices",
                ));
            }
            let p = self.params(t)?;
            let mut r = [0.0; 12];
            for (k, v) in r.iter_mut().enumerate() {
                *v = p.real(k + 1)?;
            }
            let mat = DMat3::from_cols(
                DVec3::new(r[0], r[4], r[8]),
                DVec3::new(r[1], r[5], r[9]),
                DVec3::new(r[2], r[6], r[10]),
            );
            let this = DAffine3::from_mat3_translation(mat, DVec3::new(r[3], r[7], r[11]));
            // The referenced matrix applies after this one.
            m = this * m;
            cur = t;
        }
        Ok(m)
    }

    /// The map from an entity's own coordinates to model millimetres.
    fn model_map(&self, d: &'a DirEntry) -> Result<DAffine3, IgesError> {
        Ok(DAffine3::from_scale(DVec3::splat(self.to_mm)) * self.transform_chain(d)?)
    }

    /// An entity's own transformation chain acting on millimetre
    /// coordinates (for parents whose members are already in mm).
    fn chain_in_mm(&self, d: &'a DirEntry) -> Result<DAffine3, IgesError> {
        let s = DAffine3::from_scale(DVec3::splat(self.to_mm));
        let inv = DAffine3::from_scale(DVec3::splat(1.0 / self.to_mm));
        Ok(s * self.transform_chain(d)? * inv)
    }

    fn space_map(&self, d: &'a DirEntry, space: Space) -> Result<DAffine3, IgesError> {
        match space {
            Space::Model => self.model_map(d),
            Space::Param => self.transform_chain(d),
        }
    }

    /// A curve entity as exact NURBS pieces (composites give several).
    pub fn curve(
        &self,
        d: &'a DirEntry,
        space: Space,
        depth: usize,
    ) -> Result<Vec<NurbsCurve>, IgesError> {
        if depth > MAX_POINTER_DEPTH {
            return Err(self.ctx.err(
                d.line,
                Some(d.entity_ref()),
                "composite curves nested too deeply (cyclic?)",
            ));
        }
        let p = self.params(d)?;
        let geo = |r: Result<NurbsCurve, trusurf_geometry::GeometryError>| {
            r.map_err(|e| p.err(1, e.to_string()))
        };
        let m = self.space_map(d, space)?;
        let curves = match d.entity_type {
            100 => {
                let zt = p.real(1)?;
                let c = DVec3::new(p.real(2)?, p.real(3)?, zt);
                let s = DVec3::new(p.real(4)?, p.real(5)?, zt);
                let e = DVec3::new(p.real(6)?, p.real(7)?, zt);
                let r = (s - c).length();
                if !(r > 0.0) {
                    return Err(p.err(4, "circular arc of zero radius"));
                }
                let a0 = (s.y - c.y).atan2(s.x - c.x);
                let mut a1 = (e.y - c.y).atan2(e.x - c.x);
                let closure = 1e-9 * r.max(1.0);
                if (e - s).length() <= closure {
                    a1 = a0 + std::f64::consts::TAU;
                } else if a1 <= a0 {
                    a1 += std::f64::consts::TAU;
                }
                vec![geo(NurbsCurve::arc(c, DVec3::X, DVec3::Y, r, a0, a1))?]
            }
            102 => {
                let n = p.count(1, 1)?;
                let mut out = Vec::new();
                for k in 0..n {
                    let sub = self.entry(p.ptr(2 + k)?, d)?;
                    out.extend(self.curve(sub, space, depth + 1)?);
                }
                // Members carry their own transforms; this one's applies on top.
                let own = match space {
                    Space::Model => self.chain_in_mm(d)?,
                    Space::Param => self.transform_chain(d)?,
                };
                return Ok(out.iter().map(|c| c.transformed(&own)).collect());
            }
            106 => {
                let ip = p.int(1)?;
                let (stride, n_at) = match ip {
                    1 => (2, 2),
                    2 => (3, 2),
                    3 => (6, 2),
                    _ => {
                        return Err(p.err(
                            1,
                            format!("copious data interpretation flag {ip} is not 1, 2 or 3"),
                        ))
                    }
                };
                let first = if ip == 1 { 4 } else { 3 };
                let n = p.count(n_at, stride)?;
                if n < 2 {
                    return Err(p.err(n_at, "copious data with fewer than two points"));
                }
                let zt = if ip == 1 { p.real(3)? } else { 0.0 };
                let mut pts = Vec::with_capacity(n);
                for k in 0..n {
                    let i = first + k * stride;
                    let z = if ip == 1 { zt } else { p.real(i + 2)? };
                    pts.push(DVec3::new(p.real(i)?, p.real(i + 1)?, z));
                }
                pts.dedup_by(|a, b| (*a - *b).length() == 0.0);
                pts.windows(2)
                    .map(|w| NurbsCurve::line(w[0], w[1]))
                    .collect()
            }
            104 => vec![conic_arc(&p)?],
            110 => vec![NurbsCurve::line(p.point(1)?, p.point(4)?)],
            112 => self.parametric_spline(&p)?,
            126 => vec![self.bspline_curve(&p)?],
            t => {
                let mut e = p.err(
                    0,
                    format!(
                        "entity type {t} ({}) is not a curve trusurf can read here",
                        type_name(t)
                    ),
                );
                e.unsupported = UNSUPPORTED_CURVES.contains(&t);
                return Err(e);
            }
        };
        Ok(curves.iter().map(|c| c.transformed(&m)).collect())
    }

    fn bspline_curve(&self, p: &Params<'_>) -> Result<NurbsCurve, IgesError> {
        let k = p.int(1)?;
        let deg = p.int(2)?;
        if !(1..=trusurf_geometry::basis::MAX_DEGREE as i64).contains(&deg) {
            return Err(p.err(
                2,
                format!(
                    "degree {deg} is outside 1..={}",
                    trusurf_geometry::basis::MAX_DEGREE
                ),
            ));
        }
        if k < deg {
            return Err(p.err(1, format!("upper index {k} is too small for degree {deg}")));
        }
        let n_ctrl = (k as u64 + 1) as usize;
        let n_knots = n_ctrl + deg as usize + 1;
        // Knots, weights, points, V0 V1: check the parameters exist first.
        let need = 6 + n_knots + n_ctrl * 4 + 2;
        if (k as u128) > 1u128 << 40 || p.toks.len() < need + 1 {
            return Err(p.err(
                1,
                format!(
                    "{n_ctrl} control points need {need} parameters, only {} given",
                    p.toks.len().saturating_sub(1)
                ),
            ));
        }
        let mut knots = Vec::with_capacity(n_knots);
        for i in 0..n_knots {
            knots.push(p.real(7 + i)?);
        }
        let wb = 7 + n_knots;
        let mut w = Vec::with_capacity(n_ctrl);
        for i in 0..n_ctrl {
            w.push(p.real(wb + i)?);
        }
        let pb = wb + n_ctrl;
        let mut pts = Vec::with_capacity(n_ctrl);
        for i in 0..n_ctrl {
            pts.push(p.point(pb + 3 * i)?);
        }
        let vb = pb + 3 * n_ctrl;
        let (v0, v1) = (p.real(vb)?, p.real(vb + 1)?);
        NurbsCurve::new(deg as usize, knots, &pts, &w, Some((v0, v1)))
            .map_err(|e| p.err(7, e.to_string()))
    }

    /// IGES 112: piecewise cubic polynomials, converted to Bezier pieces.
    fn parametric_spline(&self, p: &Params<'_>) -> Result<Vec<NurbsCurve>, IgesError> {
        let n = p.count(4, 13)?;
        let tb = 5;
        let cb = tb + n + 1;
        let mut out = Vec::with_capacity(n);
        for s in 0..n {
            let h = p.real(tb + s + 1)? - p.real(tb + s)?;
            let mut c = [[0.0; 4]; 3];
            for (axis, ca) in c.iter_mut().enumerate() {
                for (k, v) in ca.iter_mut().enumerate() {
                    *v = p.real(cb + 12 * s + 4 * axis + k)?;
                }
            }
            let a = DVec3::new(c[0][0], c[1][0], c[2][0]);
            let b = DVec3::new(c[0][1], c[1][1], c[2][1]) * h;
            let cc = DVec3::new(c[0][2], c[1][2], c[2][2]) * h * h;
            let dd = DVec3::new(c[0][3], c[1][3], c[2][3]) * h * h * h;
            let pts = [
                a,
                a + b / 3.0,
                a + 2.0 * b / 3.0 + cc / 3.0,
                a + b + cc + dd,
            ];
            let knots = vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
            out.push(
                NurbsCurve::new(3, knots, &pts, &[1.0; 4], None)
                    .map_err(|e| p.err(cb, e.to_string()))?,
            );
        }
        Ok(out)
    }

    fn one_curve(&self, d: &'a DirEntry, space: Space) -> Result<NurbsCurve, IgesError> {
        let pieces = self.curve(d, space, 0)?;
        NurbsCurve::join(&pieces)
            .map_err(|e| self.ctx.err(d.line, Some(d.entity_ref()), e.to_string()))
    }

    /// A surface entity.
    fn surface(&self, d: &'a DirEntry) -> Result<Base, IgesError> {
        let p = self.params(d)?;
        let m = self.model_map(d)?;
        // For surfaces built from member entities already in mm.
        let own = self.chain_in_mm(d)?;
        let geo = |r: Result<NurbsSurface, trusurf_geometry::GeometryError>| {
            r.map_err(|e| p.err(1, e.to_string()))
        };
        match d.entity_type {
            128 => Ok(Base::Native(self.bspline_surface(&p)?.transformed(&m))),
            108 => {
                let n = DVec3::new(p.real(1)?, p.real(2)?, p.real(3)?);
                let dd = p.real(4)?;
                let len2 = n.length_squared();
                if !(len2 > 0.0) {
                    return Err(p.err(1, "plane with a zero normal"));
                }
                let origin = m.transform_point3(n * (dd / len2));
                let normal = (m.matrix3 * n).normalize();
                Ok(Base::Unbounded(AnalyticSurface::Plane { origin, normal }))
            }
            120 => {
                let axis = self.entry(p.ptr(1)?, d)?;
                self.expect_type(axis, d, &[110], "a line (110) as the axis")?;
                let ap = self.params(axis)?;
                let am = self.model_map(axis)?;
                let (a0, a1) = (
                    am.transform_point3(ap.point(1)?),
                    am.transform_point3(ap.point(4)?),
                );
                let gen = self.entry(p.ptr(2)?, d)?;
                let profile = self.one_curve(gen, Space::Model)?;
                let (sa, ta) = (p.real(3)?, p.real(4)?);
                let s = geo(NurbsSurface::revolve(&profile, a0, a1 - a0, sa, ta))?;
                // IGES parameterises (t along the generatrix, theta): keep
                // its natural normal s_t x s_theta.
                Ok(Base::Converted(s.swapped_uv().transformed(&own)))
            }
            118 => {
                let c0 = self.one_curve(self.entry(p.ptr(1)?, d)?, Space::Model)?;
                let mut c1 = self.one_curve(self.entry(p.ptr(2)?, d)?, Space::Model)?;
                if p.int_or(3, 0)? == 1 {
                    c1 = c1.reversed();
                }
                Ok(Base::Converted(
                    geo(NurbsSurface::ruled(&c0, &c1))?.transformed(&own),
                ))
            }
            122 => {
                let c0 = self.one_curve(self.entry(p.ptr(1)?, d)?, Space::Model)?;
                let end = self.to_mm * p.point(2)?;
                let start = c0.point(c0.domain().0);
                let c1 = c0.transformed(&DAffine3::from_translation(end - start));
                Ok(Base::Converted(
                    geo(NurbsSurface::ruled(&c0, &c1))?.transformed(&own),
                ))
            }
            190..=198 => Ok(Base::Unbounded(self.analytic(d, &p)?.transformed(&own))),
            140 => {
                // Offset surface: the base moved along its unit natural
                // normal by D (params 1-3, the offset indicator, only say
                // which side D's sign already gives).
                let dist = p.real(4)? * self.to_mm;
                if !dist.is_finite() {
                    return Err(p.err(4, "offset distance is not a number"));
                }
                let bd = self.entry(p.ptr(5)?, d)?;
                match self.surface(bd)? {
                    Base::Native(s) => Ok(Base::Native(s.offset_by(dist).transformed(&own))),
                    Base::Converted(s) => Ok(Base::Converted(s.offset_by(dist).transformed(&own))),
                    Base::Unbounded(_) => {
                        let mut e = p.err(
                            5,
                            "an offset of an unbounded analytic surface is not read yet",
                        );
                        e.unsupported = true;
                        Err(e)
                    }
                }
            }
            t => {
                let mut e = p.err(
                    0,
                    format!(
                        "entity type {t} ({}) is not a surface trusurf can read",
                        type_name(t)
                    ),
                );
                e.unsupported = UNSUPPORTED_SURFACES.contains(&t);
                Err(e)
            }
        }
    }

    /// A point entity (116), in model mm.
    fn point_entity(&self, de: usize, from: &'a DirEntry) -> Result<DVec3, IgesError> {
        let d = self.entry(de, from)?;
        self.expect_type(d, from, &[116], "a point (116)")?;
        Ok(self
            .model_map(d)?
            .transform_point3(self.params(d)?.point(1)?))
    }

    /// A direction entity (123), unit, in model space.
    fn direction_entity(&self, de: usize, from: &'a DirEntry) -> Result<DVec3, IgesError> {
        let d = self.entry(de, from)?;
        self.expect_type(d, from, &[123], "a direction (123)")?;
        let v = self.transform_chain(d)?.matrix3 * self.params(d)?.point(1)?;
        v.try_normalize().ok_or_else(|| {
            self.ctx
                .err(d.line, Some(d.entity_ref()), "zero direction vector")
        })
    }

    /// IGES 190-198: plane, cylinder, cone, sphere and torus surfaces.
    fn analytic(&self, d: &'a DirEntry, p: &Params<'_>) -> Result<AnalyticSurface, IgesError> {
        let pt = |i: usize| -> Result<DVec3, IgesError> { self.point_entity(p.ptr(i)?, d) };
        let dir = |i: usize| -> Result<DVec3, IgesError> { self.direction_entity(p.ptr(i)?, d) };
        let opt_dir = |i: usize| -> Result<Option<DVec3>, IgesError> {
            if i < p.toks.len() && p.ptr(i)? != 0 {
                dir(i).map(Some)
            } else {
                Ok(None)
            }
        };
        let len = |i: usize| -> Result<f64, IgesError> {
            let r = p.real(i)? * self.to_mm;
            if r > 0.0 {
                Ok(r)
            } else {
                Err(p.err(i, format!("parameter {i}: radius {r} must be positive")))
            }
        };
        let frame = |o: DVec3, axis: DVec3, xref: Option<DVec3>| {
            Frame::new(o, axis, xref).map_err(|e| p.err(1, e.to_string()))
        };
        Ok(match d.entity_type {
            190 => AnalyticSurface::Plane {
                origin: pt(1)?,
                normal: dir(2)?,
            },
            192 => AnalyticSurface::Cylinder {
                frame: frame(pt(1)?, dir(2)?, opt_dir(4)?)?,
                radius: len(3)?,
            },
            194 => {
                let half = p.real(4)?.to_radians();
                if !(half > 0.0 && half < std::f64::consts::FRAC_PI_2) {
                    return Err(p.err(4, "cone semi-angle must be between 0 and 90 degrees"));
                }
                AnalyticSurface::Cone {
                    frame: frame(pt(1)?, dir(2)?, opt_dir(5)?)?,
                    radius: len(3)?,
                    half_angle: half,
                }
            }
            196 => {
                let axis = opt_dir(3)?.unwrap_or(DVec3::Z);
                AnalyticSurface::Sphere {
                    frame: frame(pt(1)?, axis, opt_dir(4)?)?,
                    radius: len(2)?,
                }
            }
            198 => AnalyticSurface::Torus {
                frame: frame(pt(1)?, dir(2)?, opt_dir(5)?)?,
                major: len(3)?,
                minor: len(4)?,
            },
            t => return Err(p.err(0, format!("entity type {t} is not an analytic surface"))),
        })
    }

    fn bspline_surface(&self, p: &Params<'_>) -> Result<NurbsSurface, IgesError> {
        let (k1, k2, m1, m2) = (p.int(1)?, p.int(2)?, p.int(3)?, p.int(4)?);
        let maxd = trusurf_geometry::basis::MAX_DEGREE as i64;
        for (i, m) in [(3, m1), (4, m2)] {
            if !(1..=maxd).contains(&m) {
                return Err(p.err(i, format!("degree {m} is outside 1..={maxd}")));
            }
        }
        if k1 < m1 || k2 < m2 {
            return Err(p.err(
                1,
                format!("upper indices {k1}, {k2} are too small for degrees {m1}, {m2}"),
            ));
        }
        let have = p.toks.len() as u128;
        let (nu, nv) = (k1 as u128 + 1, k2 as u128 + 1);
        let need = 9 + (nu + m1 as u128 + 1) + (nv + m2 as u128 + 1) + 4 * nu * nv + 4;
        if need > have {
            return Err(p.err(
                1,
                format!(
                    "a {nu} x {nv} control net needs {need} parameters, only {} given",
                    have.saturating_sub(1)
                ),
            ));
        }
        let (nu, nv) = (nu as usize, nv as usize);
        let periodic = [p.int(8)? == 1, p.int(9)? == 1];
        let mut i = 10;
        let mut read = |n: usize| -> Result<Vec<f64>, IgesError> {
            let v = (0..n)
                .map(|k| p.real(i + k))
                .collect::<Result<Vec<_>, _>>()?;
            i += n;
            Ok(v)
        };
        let ku = read(nu + m1 as usize + 1)?;
        let kv = read(nv + m2 as usize + 1)?;
        let w = read(nu * nv)?;
        let xyz = read(3 * nu * nv)?;
        let r = read(4)?;
        let points = xyz
            .chunks_exact(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect();
        NurbsSurface::new(SurfaceSpec {
            degree: (m1 as usize, m2 as usize),
            count: (nu, nv),
            knots: (ku, kv),
            points,
            weights: w,
            domain: Some([(r[0], r[1]), (r[2], r[3])]),
            periodic,
        })
        .map_err(|e| p.err(10, e.to_string()))
    }

    /// Curves of a 142 curve on a parametric surface: `(uv, model)`.
    fn curve_on_surface(
        &self,
        d: &'a DirEntry,
        from: &DirEntry,
        native: bool,
    ) -> Result<LoopCurves, IgesError> {
        self.expect_type(d, from, &[142], "a curve on a parametric surface (142)")?;
        let p = self.params(d)?;
        let (bptr, cptr) = (p.ptr(3)?, p.ptr(4)?);
        let preference = TrimPreference::from_flag(p.int_or(5, 0)?);
        let uv = if bptr != 0 && native {
            self.curve(self.entry(bptr, d)?, Space::Param, 0)?
        } else {
            Vec::new()
        };
        let model = if cptr != 0 {
            self.curve(self.entry(cptr, d)?, Space::Model, 0)?
        } else {
            Vec::new()
        };
        Ok(LoopCurves {
            uv,
            model,
            preference,
        })
    }

    /// Turns a base and its trimming curves into a face.
    fn make_face(
        &mut self,
        d: &'a DirEntry,
        base: Base,
        outer: Option<LoopCurves>,
        holes: Vec<LoopCurves>,
        surface_de: &DirEntry,
    ) -> Result<Option<Face>, IgesError> {
        let origin = FaceOrigin {
            entity_type: d.entity_type,
            de: d.de,
            surface_type: surface_de.entity_type,
            surface_de: surface_de.de,
        };
        let surface = match base {
            Base::Native(s) | Base::Converted(s) => s,
            Base::Unbounded(a) => {
                let Some(model) = outer.as_ref().map(|l| &l.model).filter(|m| !m.is_empty()) else {
                    self.warnings.push(format!(
                        "DE {} ({}): an unbounded {} with no model-space boundary: skipped",
                        d.de,
                        type_name(d.entity_type),
                        type_name(surface_de.entity_type)
                    ));
                    return Ok(None);
                };
                let pts: Vec<DVec3> = model
                    .iter()
                    .chain(holes.iter().flat_map(|h| &h.model))
                    .flat_map(|c| c.sample(BOUNDARY_SAMPLES_PER_SPAN).into_iter().map(|x| x.1))
                    .collect();
                a.patch_covering(&pts)
                    .map_err(|e| self.ctx.err(d.line, Some(d.entity_ref()), e.to_string()))?
            }
        };
        let tolerance = self.trim_agreement(&surface);
        let mk =
            |l: LoopCurves| TrimLoop::checked(&surface, l.uv, l.model, l.preference, tolerance);
        let outer = outer.filter(LoopCurves::is_given).map(mk);
        let holes: Vec<TrimLoop> = holes
            .into_iter()
            .filter(LoopCurves::is_given)
            .map(mk)
            .collect();
        let open_limit =
            (TRIM_AGREEMENT_RESOLUTIONS * self.global.resolution * self.to_mm).max(TRIM_LOOP_GAP);
        for l in outer.iter().chain(&holes) {
            let (gap, at) = l.largest_gap(&surface);
            if gap > open_limit {
                self.warnings.push(format!(
                    "DE {} ({}): a trimming loop does not close: its curves' ends are {gap:.3e} mm apart at ({:.6}, {:.6}, {:.6})",
                    d.de,
                    type_name(d.entity_type),
                    at.x,
                    at.y,
                    at.z
                ));
            }
        }
        Ok(Some(Face {
            surface,
            outer,
            holes,
            reversed: false,
            origin,
        }))
    }

    /// `Ok(Some(x))` for a result, `Ok(None)` with a warning for an
    /// entity trusurf does not read yet, the error otherwise.
    fn supported<T>(
        &mut self,
        d: &DirEntry,
        r: Result<T, IgesError>,
    ) -> Result<Option<T>, IgesError> {
        match r {
            Ok(x) => Ok(Some(x)),
            Err(e) if e.unsupported => {
                self.warnings.push(format!(
                    "DE {} ({}) skipped: {}",
                    d.de,
                    type_name(d.entity_type),
                    e.message
                ));
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }

    /// IGES 144.
    fn trimmed_surface(&mut self, d: &'a DirEntry) -> Result<Option<Face>, IgesError> {
        let p = self.params(d)?;
        let sd = self.entry(p.ptr(1)?, d)?;
        let Some(base) = self.supported(d, self.surface(sd))? else {
            return Ok(None);
        };
        let native = matches!(base, Base::Native(_));
        let n1 = p.int(2)?;
        let n2 = p.count(3, 1)?;
        let pto = p.ptr(4)?;
        let outer = if n1 != 0 && pto != 0 {
            Some(self.curve_on_surface(self.entry(pto, d)?, d, native)?)
        } else {
            None
        };
        let mut holes = Vec::with_capacity(n2);
        for k in 0..n2 {
            holes.push(self.curve_on_surface(self.entry(p.ptr(5 + k)?, d)?, d, native)?);
        }
        self.warn_unusable_trims(d, native, &outer, &holes);
        self.make_face(d, base, outer, holes, sd)
    }

    fn warn_unusable_trims(
        &mut self,
        d: &DirEntry,
        native: bool,
        outer: &Option<LoopCurves>,
        holes: &[LoopCurves],
    ) {
        let empty = outer.iter().chain(holes).any(|l| !l.is_given());
        if empty && !native {
            self.warnings.push(format!(
                "DE {}: a trimming loop given only in the parameter space of a converted analytic surface was ignored",
                d.de
            ));
        }
    }

    /// IGES 143 with its 141 boundaries (the first is the outer one).
    fn bounded_surface(&mut self, d: &'a DirEntry) -> Result<Option<Face>, IgesError> {
        let p = self.params(d)?;
        let sd = self.entry(p.ptr(2)?, d)?;
        let Some(base) = self.supported(d, self.surface(sd))? else {
            return Ok(None);
        };
        let native = matches!(base, Base::Native(_));
        let n = p.count(3, 1)?;
        let mut loops = Vec::with_capacity(n);
        for k in 0..n {
            let bd = self.entry(p.ptr(4 + k)?, d)?;
            self.expect_type(bd, d, &[141], "a boundary (141)")?;
            let bp = self.params(bd)?;
            let preference = TrimPreference::from_flag(bp.int_or(2, 0)?);
            let nc = bp.count(4, 3)?;
            let (mut uv, mut model) = (Vec::new(), Vec::new());
            let mut i = 5;
            for _ in 0..nc {
                let c = bp.ptr(i)?;
                let kk = bp.count(i + 2, 1)?;
                let curves = self.curve(self.entry(c, bd)?, Space::Model, 0)?;
                // SENSE 2: the boundary runs the curve backwards.
                model.extend(oriented(curves, bp.int(i + 1)? != 2));
                if native {
                    for q in 0..kk {
                        uv.extend(self.curve(
                            self.entry(bp.ptr(i + 3 + q)?, bd)?,
                            Space::Param,
                            0,
                        )?);
                    }
                }
                i += 3 + kk;
            }
            loops.push(LoopCurves {
                uv,
                model,
                preference,
            });
        }
        let mut it = loops.into_iter();
        let outer = it.next();
        let holes: Vec<_> = it.collect();
        self.make_face(d, base, outer, holes, sd)
    }

    /// IGES 186 -> 514 -> 510 (with 508 loops over 504 edges).
    fn solid(&mut self, d: &'a DirEntry, out: &mut Vec<Face>) -> Result<(), IgesError> {
        let p = self.params(d)?;
        let mut shells = vec![(p.ptr(1)?, p.int_or(2, 1)? != 0)];
        let nv = p.count(3, 2)?;
        for k in 0..nv {
            shells.push((p.ptr(4 + 2 * k)?, p.int(5 + 2 * k)? != 0));
        }
        for (sde, s_of) in shells {
            let sh = self.entry(sde, d)?;
            self.expect_type(sh, d, &[514], "a shell (514)")?;
            let sp = self.params(sh)?;
            let nf = sp.count(1, 2)?;
            for k in 0..nf {
                let fd = self.entry(sp.ptr(2 + 2 * k)?, sh)?;
                let f_of = sp.int(3 + 2 * k)? != 0;
                self.expect_type(fd, sh, &[510], "a face (510)")?;
                if let Some(mut f) = self.brep_face(fd)? {
                    f.reversed = f_of != s_of;
                    out.push(f);
                }
            }
        }
        Ok(())
    }

    fn brep_face(&mut self, d: &'a DirEntry) -> Result<Option<Face>, IgesError> {
        let p = self.params(d)?;
        let sd = self.entry(p.ptr(1)?, d)?;
        let Some(base) = self.supported(d, self.surface(sd))? else {
            return Ok(None);
        };
        let native = matches!(base, Base::Native(_));
        let n = p.count(2, 1)?;
        let outer_flag = p.int(3)? != 0;
        let mut loops = Vec::with_capacity(n);
        for k in 0..n {
            let ld = self.entry(p.ptr(4 + k)?, d)?;
            self.expect_type(ld, d, &[508], "a loop (508)")?;
            let lp = self.params(ld)?;
            let ne = lp.count(1, 5)?;
            let (mut uv, mut model) = (Vec::new(), Vec::new());
            let mut i = 2;
            for _ in 0..ne {
                let kind = lp.int(i)?;
                let edge_list = self.entry(lp.ptr(i + 1)?, ld)?;
                let ndx = lp.int(i + 2)?;
                let kk = lp.count(i + 4, 2)?;
                if kind == 0 {
                    self.expect_type(edge_list, ld, &[504], "an edge list (504)")?;
                    let ep = self.params(edge_list)?;
                    let ned = ep.count(1, 5)? as i64;
                    if ndx < 1 || ndx > ned {
                        return Err(lp.err(i + 2, format!("edge index {ndx} outside 1..={ned}")));
                    }
                    let cde = ep.ptr(2 + 5 * (ndx as usize - 1))?;
                    let c = self.curve(self.entry(cde, edge_list)?, Space::Model, 0)?;
                    // The loop runs the edge backwards when its flag is 0.
                    model.extend(oriented(c, lp.int(i + 3)? != 0));
                }
                if native {
                    for q in 0..kk {
                        let cde = lp.ptr(i + 6 + 2 * q)?;
                        uv.extend(self.curve(self.entry(cde, ld)?, Space::Param, 0)?);
                    }
                }
                i += 5 + 2 * kk;
            }
            loops.push(LoopCurves {
                uv,
                model,
                preference: TrimPreference::Unspecified,
            });
        }
        let (outer, holes) = if outer_flag && !loops.is_empty() {
            let mut it = loops.into_iter();
            (it.next(), it.collect())
        } else {
            (None, loops)
        };
        self.make_face(d, base, outer, holes, sd)
    }

    /// Follows pointers from one entity to the faces it defines.
    fn collect(
        &mut self,
        d: &'a DirEntry,
        depth: usize,
        seen: &mut HashSet<usize>,
        out: &mut Vec<Face>,
        skipped: &mut BTreeMap<u32, usize>,
    ) -> Result<(), IgesError> {
        if depth > MAX_POINTER_DEPTH {
            return Err(self.ctx.err(
                d.line,
                Some(d.entity_ref()),
                "groups or subfigures nested too deeply (cyclic?)",
            ));
        }
        if !seen.insert(d.de) {
            return Ok(());
        }
        match d.entity_type {
            144 => {
                let r = self.trimmed_surface(d);
                out.extend(self.supported(d, r)?.flatten());
            }
            143 => {
                let r = self.bounded_surface(d);
                out.extend(self.supported(d, r)?.flatten());
            }
            510 => {
                // A B-rep face that no shell holds (some exporters write
                // faces alone): a face all the same.
                self.warnings.push(format!(
                    "B-rep face DE {} (510) belongs to no shell (186/514): read as a face",
                    d.de
                ));
                let r = self.brep_face(d);
                out.extend(self.supported(d, r)?.flatten());
            }
            186 => {
                let mut faces = Vec::new();
                let r = self.solid(d, &mut faces);
                if self.supported(d, r)?.is_some() {
                    out.extend(faces);
                }
            }
            128 | 118 | 120 | 122 => {
                let base = self.surface(d)?;
                out.extend(self.make_face(d, base, None, Vec::new(), d)?);
            }
            402 if matches!(d.form, 1 | 7 | 14 | 15) => {
                let p = self.params(d)?;
                let n = p.count(1, 1)?;
                for k in 0..n {
                    let m = self.entry(p.ptr(2 + k)?, d)?;
                    self.collect(m, depth + 1, seen, out, skipped)?;
                }
            }
            408 => {
                let p = self.params(d)?;
                let def = self.entry(p.ptr(1)?, d)?;
                self.expect_type(def, d, &[308], "a subfigure definition (308)")?;
                let shift = p.point(2)? * self.to_mm;
                let scale = p.real_or(5, 1.0)?;
                let m = self.chain_in_mm(d)?;
                let place = m
                    * DAffine3::from_translation(shift)
                    * DAffine3::from_scale(DVec3::splat(scale));
                let dp = self.params(def)?;
                let n = dp.count(3, 1)?;
                let mut inner = Vec::new();
                let mut inner_seen = HashSet::new();
                for k in 0..n {
                    let m = self.entry(dp.ptr(4 + k)?, def)?;
                    self.collect(m, depth + 1, &mut inner_seen, &mut inner, skipped)?;
                }
                let tmp = trusurf_geometry::Model {
                    faces: inner,
                    info: Default::default(),
                };
                out.extend(tmp.transformed(&place).faces);
            }
            // Attributes, and subfigure definitions (placed only by 408s).
            124 | 308 | 314 | 406 => {}
            t => *skipped.entry(t).or_insert(0) += 1,
        }
        Ok(())
    }

    /// All faces of the part: everything reachable from the independent
    /// entities (the blank status is not trusted); when the status flags
    /// make nothing independent, every face-defining entity is used.
    pub fn faces(&mut self) -> Result<Vec<Face>, IgesError> {
        let mut out = Vec::new();
        let mut seen = HashSet::new();
        let mut skipped = BTreeMap::new();
        let dir = self.dir;
        // Surfaces used by faces are not faces of their own, and faces
        // held by a shell are read through their solid.
        let mut consumed = HashSet::new();
        let mut shell_faces = HashSet::new();
        for d in dir.iter().filter(|d| d.entity_type == 514) {
            if let Ok(p) = self.params(d) {
                let n = p.count(1, 2).unwrap_or(0);
                shell_faces.extend((0..n).filter_map(|k| p.ptr(2 + 2 * k).ok()));
            }
        }
        for d in dir {
            if matches!(d.entity_type, 144 | 143 | 510 | 142 | 141) {
                if let Ok(p) = self.params(d) {
                    // Position of the surface pointer in each entity.
                    let idx = match d.entity_type {
                        143 | 142 => 2,
                        141 => 3,
                        _ => 1,
                    };
                    if let Ok(s) = p.ptr(idx) {
                        consumed.insert(s);
                    }
                }
            }
        }
        for d in dir.iter().filter(|d| d.subordinate == 0) {
            if consumed.contains(&d.de) || shell_faces.contains(&d.de) {
                continue;
            }
            self.collect(d, 0, &mut seen, &mut out, &mut skipped)?;
        }
        if out.is_empty() {
            let fallback: Vec<_> = dir
                .iter()
                .filter(|d| {
                    matches!(d.entity_type, 144 | 143 | 186)
                        || (d.entity_type == 510 && !shell_faces.contains(&d.de))
                        || (matches!(d.entity_type, 128) && !consumed.contains(&d.de))
                })
                .collect();
            if !fallback.is_empty() {
                self.warnings.push("no independent surface entities: status flags ignored, every surface entity used".into());
                skipped.clear();
                for d in fallback {
                    self.collect(d, 0, &mut seen, &mut out, &mut skipped)?;
                }
            }
        }
        let overlong = self.overlong_param_counts.borrow();
        if let Some(first) = overlong.first() {
            self.warnings.push(format!(
                "{} directory entr{} (first DE {first}) count more parameter lines than the entity has: read up to its record delimiter",
                overlong.len(),
                if overlong.len() == 1 { "y" } else { "ies" }
            ));
        }
        drop(overlong);
        for (t, n) in skipped {
            self.warnings.push(format!(
                "skipped {n} independent {} entit{} of type {t}: not part of a surface",
                type_name(t),
                if n == 1 { "y" } else { "ies" }
            ));
        }
        Ok(out)
    }
}

/// A chain of curves in its own direction, or run backwards.
fn oriented(mut chain: Vec<NurbsCurve>, forward: bool) -> Vec<NurbsCurve> {
    if !forward {
        chain.reverse();
        for c in &mut chain {
            *c = c.reversed();
        }
    }
    chain
}

/// IGES 104 conic arc `A x^2 + B xy + C y^2 + D x + E y + F = 0` at
/// `z = ZT` from the start to the terminate point, as exact NURBS: an
/// ellipse as the affine image of a circle arc (counter-clockwise), a
/// parabola or hyperbola as one rational quadratic (the tangents at the
/// ends meet at the middle control point; the weight puts the curve through
/// the conic's point on the line from the chord's middle to it).
fn conic_arc(p: &Params<'_>) -> Result<NurbsCurve, IgesError> {
    use trusurf_geometry::glam::DVec2;
    let k: Vec<f64> = (1..=6).map(|i| p.real(i)).collect::<Result<_, _>>()?;
    let (a, b, c, d, e, f) = (k[0], k[1], k[2], k[3], k[4], k[5]);
    let zt = p.real(7)?;
    let (p0, p2) = (
        DVec2::new(p.real(8)?, p.real(9)?),
        DVec2::new(p.real(10)?, p.real(11)?),
    );
    let q = |x: DVec2| a * x.x * x.x + b * x.x * x.y + c * x.y * x.y + d * x.x + e * x.y + f;
    let grad = |x: DVec2| DVec2::new(2.0 * a * x.x + b * x.y + d, b * x.x + 2.0 * c * x.y + e);
    let bad = |msg: &str| p.err(1, format!("conic arc: {msg}"));
    let at = |v: DVec2| DVec3::new(v.x, v.y, zt);
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        // Ellipse: centre, principal axes, semi-axes.
        let det = 4.0 * a * c - b * b;
        let centre = DVec2::new((b * e - 2.0 * c * d) / det, (b * d - 2.0 * a * e) / det);
        let fc = q(centre);
        let half = 0.5 * (a - c);
        let r = half.hypot(0.5 * b);
        let (l1, l2) = (0.5 * (a + c) + r, 0.5 * (a + c) - r);
        let theta = 0.5 * b.atan2(a - c);
        let e1 = DVec2::new(theta.cos(), theta.sin());
        let e2 = DVec2::new(-e1.y, e1.x);
        if !(-fc / l1 > 0.0 && -fc / l2 > 0.0) {
            return Err(bad("an ellipse with no real points"));
        }
        let (r1, r2) = ((-fc / l1).sqrt(), (-fc / l2).sqrt());
        let angle = |pt: DVec2| {
            let w = pt - centre;
            (w.dot(e2) / r2).atan2(w.dot(e1) / r1)
        };
        let (t0, mut t1) = (angle(p0), angle(p2));
        if (p2 - p0).length() <= 1e-12 * (1.0 + p0.length()) {
            t1 = t0 + std::f64::consts::TAU;
        } else if t1 <= t0 {
            t1 += std::f64::consts::TAU;
        }
        let (x_axis, y_axis) = ((e1 * r1).extend(0.0), (e2 * r2).extend(0.0));
        return NurbsCurve::arc(at(centre), x_axis, y_axis, 1.0, t0, t1)
            .map_err(|g| bad(&g.to_string()));
    }
    // Parabola or hyperbola: one rational quadratic between the ends.
    let (g0, g2) = (grad(p0), grad(p2));
    let (d0, d2) = (DVec2::new(-g0.y, g0.x), DVec2::new(-g2.y, g2.x));
    let den = d0.perp_dot(d2);
    if den.abs() <= 1e-14 * d0.length() * d2.length() {
        return Err(bad(
            "the end tangents are parallel (the arc is too long for one piece)",
        ));
    }
    let s = (p2 - p0).perp_dot(d2) / den;
    let p1 = p0 + s * d0;
    let m = 0.5 * (p0 + p2);
    // Q(m + s (p1 - m)) = 0 for s in (0, 1).
    let dir = p1 - m;
    let qa = a * dir.x * dir.x + b * dir.x * dir.y + c * dir.y * dir.y;
    let qb = grad(m).dot(dir);
    let qc = q(m);
    let roots: Vec<f64> = if qa.abs() <= 1e-300 {
        vec![-qc / qb]
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return Err(bad("no conic point between the chord and the tangents"));
        }
        vec![
            (-qb + disc.sqrt()) / (2.0 * qa),
            (-qb - disc.sqrt()) / (2.0 * qa),
        ]
    };
    let sh = roots
        .into_iter()
        .filter(|r| *r > 0.0 && *r < 1.0)
        .fold(f64::NAN, |x, r| if x.is_nan() { r } else { x.min(r) });
    if !sh.is_finite() {
        return Err(bad("no conic point between the chord and the tangents"));
    }
    let w = sh / (1.0 - sh);
    NurbsCurve::new(
        2,
        vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
        &[at(p0), at(p1), at(p2)],
        &[1.0, w, 1.0],
        None,
    )
    .map_err(|g| bad(&g.to_string()))
}

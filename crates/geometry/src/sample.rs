//! Built-in sample models, so a new user needs no CAD file.
//!
//! `case-study` is the part of the paper's case study (its fig 9): a solid
//! of revolution 200 mm tall whose side is a revolved cubic spline with one
//! inflection (z 0-60), a cone (z 60-150, r 70 to 50) and a hemisphere of
//! radius 50 (z 150-200), on a flat base disc of radius 40. The spline's
//! control polygon is the one the reference fixture `revolved_3surf` uses,
//! so the sample can be checked against that independent model.

use std::f64::consts::{FRAC_PI_2, TAU};

use glam::DVec3;

use crate::{Face, FaceOrigin, GeometryError, Model, ModelInfo, NurbsCurve, NurbsSurface};

/// Names of the built-in samples.
pub const SAMPLE_NAMES: &[&str] = &["case-study"];

/// Meridian control points `(r, z)` of the case study's spline band.
const CASE_STUDY_SPLINE: [(f64, f64); 7] = [
    (40.0, 0.0),
    (40.0, 16.0),
    (42.0, 33.0),
    (51.0, 43.0),
    (64.0, 47.0),
    (70.0, 54.0),
    (70.0, 60.0),
];
const CASE_STUDY_SPLINE_KNOTS: [f64; 11] =
    [0.0, 0.0, 0.0, 0.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0, 1.0];
/// Cone from (r 70, z 60) to (r 50, z 150); hemisphere centre z 150.
const CONE_TOP_Z: f64 = 150.0;
const SPHERE_RADIUS: f64 = 50.0;

fn meridian_point(r: f64, z: f64) -> DVec3 {
    DVec3::new(r, 0.0, z)
}

/// Revolves a meridian (in the xz half plane) a full turn about +z.
fn revolved(profile: &NurbsCurve, index: usize) -> Result<Face, GeometryError> {
    let surface = NurbsSurface::revolve(profile, DVec3::ZERO, DVec3::Z, 0.0, TAU)?;
    Ok(Face::untrimmed(
        surface,
        FaceOrigin {
            entity_type: 128,
            de: 2 * index + 1,
            surface_type: 128,
            surface_de: 2 * index + 1,
        },
    ))
}

/// The paper's case-study part (see the module documentation).
pub fn case_study() -> Result<Model, GeometryError> {
    let (r0, _) = CASE_STUDY_SPLINE[0];
    let disc = NurbsCurve::line(DVec3::ZERO, meridian_point(r0, 0.0));
    let pts: Vec<DVec3> = CASE_STUDY_SPLINE
        .iter()
        .map(|&(r, z)| meridian_point(r, z))
        .collect();
    let spline = NurbsCurve::new(3, CASE_STUDY_SPLINE_KNOTS.to_vec(), &pts, &[1.0; 7], None)?;
    let (r1, z1) = CASE_STUDY_SPLINE[6];
    let cone = NurbsCurve::line(
        meridian_point(r1, z1),
        meridian_point(SPHERE_RADIUS, CONE_TOP_Z),
    );
    let cap = NurbsCurve::arc(
        DVec3::new(0.0, 0.0, CONE_TOP_Z),
        DVec3::X,
        DVec3::Z,
        SPHERE_RADIUS,
        0.0,
        FRAC_PI_2,
    )?;
    let faces = [disc, spline, cone, cap]
        .iter()
        .enumerate()
        .map(|(i, c)| revolved(c, i))
        .collect::<Result<Vec<_>, _>>()?;
    let mut info = ModelInfo {
        source: "sample:case-study".into(),
        units: "MM".into(),
        scale_to_mm: 1.0,
        resolution_mm: 1e-7,
        ..ModelInfo::default()
    };
    info.entity_counts.insert(128, faces.len());
    Ok(Model { faces, info })
}

/// A built-in sample by name.
pub fn by_name(name: &str) -> Option<Result<Model, GeometryError>> {
    match name {
        "case-study" => Some(case_study()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_study_is_200_tall_and_r70_wide() {
        let m = case_study().unwrap();
        let bb = m.bbox();
        assert!(
            (bb.min.z).abs() < 1e-12 && (bb.max.z - 200.0).abs() < 1e-9,
            "{bb:?}"
        );
        assert!(
            (bb.max.x - 70.0).abs() < 1e-9 && (bb.min.y + 70.0).abs() < 1e-9,
            "{bb:?}"
        );
    }
}

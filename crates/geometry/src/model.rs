//! A model: the faces of a part in millimetres, with what was learnt about
//! it while reading, and the build orientation.

use std::collections::BTreeMap;

use glam::{DAffine3, DQuat, DVec3};
use rayon::prelude::*;

use crate::bbox::{face_bbox, Aabb, BboxOptions};
use crate::face::Face;

/// Facts about where a model came from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelInfo {
    /// File path or built-in sample name.
    pub source: String,
    /// Unit name as read (`MM`, `INCH`, ...).
    pub units: String,
    /// Factor applied to the file's coordinates to get millimetres.
    pub scale_to_mm: f64,
    /// Number of entities of each type in the file, as counted in its
    /// directory section.
    pub entity_counts: BTreeMap<u32, usize>,
    /// The file's minimum resolution, in mm (chaining tolerance).
    pub resolution_mm: f64,
    /// Everything skipped or repaired while reading.
    pub warnings: Vec<String>,
}

/// A part: faces in millimetres, build direction +z.
#[derive(Clone, Debug, Default)]
pub struct Model {
    /// The faces.
    pub faces: Vec<Face>,
    /// Provenance and reading notes.
    pub info: ModelInfo,
}

/// Which model direction becomes the build direction +z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildOrientation {
    /// Unit vector, in model coordinates, that is turned to +z.
    pub up: DVec3,
}

impl Default for BuildOrientation {
    fn default() -> Self {
        Self { up: DVec3::Z }
    }
}

impl BuildOrientation {
    /// From a direction (need not be unit); `None` for a zero or
    /// non-finite vector.
    pub fn from_up(up: DVec3) -> Option<Self> {
        if !up.is_finite() {
            return None;
        }
        up.try_normalize().map(|up| Self { up })
    }

    /// The rotation that carries `up` to +z (the identity for +z, a half
    /// turn about x for -z).
    pub fn rotation(&self) -> DAffine3 {
        if (self.up - DVec3::Z).length() < f64::EPSILON {
            DAffine3::IDENTITY
        } else if (self.up + DVec3::Z).length() < f64::EPSILON {
            DAffine3::from_quat(DQuat::from_rotation_x(std::f64::consts::PI))
        } else {
            DAffine3::from_quat(DQuat::from_rotation_arc(self.up, DVec3::Z))
        }
    }
}

impl Model {
    /// The model rotated so that `orientation.up` is +z (exact: the control
    /// points are rotated).
    pub fn oriented(&self, orientation: BuildOrientation) -> Model {
        let m = orientation.rotation();
        if m == DAffine3::IDENTITY {
            return self.clone();
        }
        self.transformed(&m)
    }

    /// The model under an affine map (control points and model-space
    /// trimming curves mapped; parameter-space data unchanged).
    pub fn transformed(&self, m: &DAffine3) -> Model {
        let faces = self
            .faces
            .iter()
            .map(|f| {
                let surface = f.surface.transformed(m);
                Face {
                    outer: f.outer.as_ref().map(|l| l.transformed(m)),
                    holes: f.holes.iter().map(|l| l.transformed(m)).collect(),
                    surface,
                    reversed: f.reversed,
                    origin: f.origin.clone(),
                }
            })
            .collect();
        Model {
            faces,
            info: self.info.clone(),
        }
    }

    /// Tight bounding box of all faces.
    pub fn bbox(&self) -> Aabb {
        let opts = BboxOptions::default();
        // Faces are independent: their boxes are found in parallel.
        self.faces
            .par_iter()
            .map(|f| face_bbox(f, &opts))
            .reduce(|| Aabb::EMPTY, Aabb::union)
    }
}

//! Machine profiles: what a cutting machine needs to know to cut a layer
//! (TOML; shipped defaults in `machines/`, or a user's file).

use std::path::Path;

use serde::{Deserialize, Serialize};

/// The profiles shipped with trusurf, by name.
pub const SHIPPED: [(&str, &str); 3] = [
    ("hotwire", include_str!("../machines/hotwire.toml")),
    ("wire-edm", include_str!("../machines/wire-edm.toml")),
    ("5axis", include_str!("../machines/5axis.toml")),
];

/// Degrees by which a ruling may lean beyond a machine's `max_taper` and
/// still be reached: the rounding of a ruling limited to exactly that
/// tilt (`--max-tilt`), its angle taken back from its ends.
pub const TAPER_ROUNDING: f64 = 1e-9;

/// What kind of program a machine reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MachineKind {
    /// 4-axis G-code: X/Y on one plane, U/V on another (hot-wire towers,
    /// wire-EDM guides), both ends synchronised point for point.
    Xyuv,
    /// 5-axis APT cutter location data: `GOTO/x,y,z,i,j,k`, the tool axis
    /// along the ruling.
    Cl,
}

/// Which face of the sheet a plane is measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlaneFrom {
    /// The sheet's bottom face.
    Bottom,
    /// The sheet's top face.
    Top,
    /// The sheet's middle.
    Mid,
}

/// A plane across the wire (a tower's, a guide's), as a distance from one
/// face of the sheet along the layer's axis.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AxisPlane {
    /// The face it is measured from.
    pub from: PlaneFrom,
    /// Distance (mm, positive up).
    pub offset: f64,
}

impl AxisPlane {
    /// Its height for a sheet spanning `z_bottom..z_top`.
    pub fn height(&self, z_bottom: f64, z_top: f64) -> f64 {
        let base = match self.from {
            PlaneFrom::Bottom => z_bottom,
            PlaneFrom::Top => z_top,
            PlaneFrom::Mid => 0.5 * (z_bottom + z_top),
        };
        base + self.offset
    }
}

/// A machine profile.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MachineProfile {
    /// Its name.
    pub name: String,
    /// What it is, for the program's header.
    #[serde(default)]
    pub description: String,
    /// The program it reads.
    pub kind: MachineKind,
    /// Cutting feed (mm/min).
    pub feed: f64,
    /// G93 inverse-time feed (each move's `F` is 1 / its minutes) instead
    /// of G94 (mm/min).
    #[serde(default)]
    pub inverse_time: bool,
    /// Kerf or tool radius per side (mm): the path moves this far out
    /// along the surface normal, so the cut edge is the ruling.
    #[serde(default)]
    pub kerf: f64,
    /// Lead-in and lead-out length along the outward normal (mm).
    #[serde(default)]
    pub lead: f64,
    /// Rapid moves stay this far outside the part (mm).
    #[serde(default)]
    pub clearance: f64,
    /// Machine X/Y of the part's lowest model x and y (where the sheets
    /// sit on the machine).
    #[serde(default)]
    pub origin: [f64; 2],
    /// Code that turns the wire's heat or the generator on (XYUV).
    #[serde(default)]
    pub power_on: String,
    /// Code that turns it off (XYUV).
    #[serde(default)]
    pub power_off: String,
    /// Dwell after power on before moving (s; XYUV).
    #[serde(default)]
    pub dwell: f64,
    /// The X/Y plane (first tower, lower guide; XYUV).
    pub xy_plane: Option<AxisPlane>,
    /// The U/V plane (second tower, upper guide; XYUV).
    pub uv_plane: Option<AxisPlane>,
    /// The tool tip's distance below the sheet's bottom face along the
    /// tool axis (mm; CL).
    #[serde(default)]
    pub tip_below: f64,
    /// The largest angle (degrees) between the wire or tool axis and the
    /// layer axis the machine reaches: a wire-EDM's taper, a 5-axis head's
    /// tilt, a hot-wire's towers' travel over their distance apart. A
    /// layer whose rulings tilt further cannot be cut as programmed (its
    /// program says so, and `nc/index.json`); absent, not checked.
    #[serde(default)]
    pub max_taper: Option<f64>,
}

/// What is wrong with a machine profile.
#[derive(Debug, thiserror::Error)]
pub enum MachineError {
    /// Not a shipped name, and no such file.
    #[error("no machine named {0:?} (shipped: hotwire, wire-edm, 5axis) and no such file")]
    Unknown(String),
    /// The file cannot be read.
    #[error("{path}: {message}")]
    Read {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The TOML is not a profile.
    #[error("{source_name}: {message}")]
    Parse {
        /// Where it came from.
        source_name: String,
        /// What was wrong (with the line, from the TOML parser).
        message: String,
    },
    /// A value is out of range.
    #[error("{source_name}: {message}")]
    Invalid {
        /// Where it came from.
        source_name: String,
        /// What was wrong.
        message: String,
    },
}

impl MachineProfile {
    /// A shipped profile by name, or a TOML file.
    pub fn load(name_or_file: &str) -> Result<Self, MachineError> {
        if let Some((_, text)) = SHIPPED.iter().find(|(n, _)| *n == name_or_file) {
            return Self::from_toml(text, name_or_file);
        }
        let path = Path::new(name_or_file);
        if !path.exists() {
            return Err(MachineError::Unknown(name_or_file.to_string()));
        }
        let text = std::fs::read_to_string(path).map_err(|e| MachineError::Read {
            path: name_or_file.to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml(&text, name_or_file)
    }

    /// Whether the machine reaches a taper of `degrees` from the layer
    /// axis (every taper, where the profile sets no [`Self::max_taper`]),
    /// to [`TAPER_ROUNDING`].
    pub fn reaches_taper(&self, degrees: f64) -> bool {
        self.max_taper.is_none_or(|m| degrees <= m + TAPER_ROUNDING)
    }

    /// A profile from TOML text (`source_name` for the messages).
    pub fn from_toml(text: &str, source_name: &str) -> Result<Self, MachineError> {
        let p: Self = toml::from_str(text).map_err(|e| MachineError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        let invalid = |message: String| MachineError::Invalid {
            source_name: source_name.to_string(),
            message,
        };
        if !(p.feed > 0.0 && p.feed.is_finite()) {
            return Err(invalid(format!("feed must be positive, not {}", p.feed)));
        }
        for (what, v) in [
            ("kerf", p.kerf),
            ("lead", p.lead),
            ("clearance", p.clearance),
            ("dwell", p.dwell),
            ("tip_below", p.tip_below),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(invalid(format!("{what} must be 0 or more, not {v}")));
            }
        }
        if let Some(t) = p.max_taper.filter(|t| !(*t > 0.0 && *t <= 90.0)) {
            return Err(invalid(format!(
                "max_taper must be an angle of more than 0 and at most 90 degrees, not {t}"
            )));
        }
        if !p.origin.iter().all(|x| x.is_finite()) {
            return Err(invalid("origin must be two finite numbers".into()));
        }
        if p.kind == MachineKind::Xyuv {
            match (p.xy_plane, p.uv_plane) {
                (Some(a), Some(b)) if a.offset.is_finite() && b.offset.is_finite() => {
                    // The two planes must stay apart for every sheet.
                    if a.from == b.from && a.offset == b.offset {
                        return Err(invalid("xy_plane and uv_plane are the same plane".into()));
                    }
                }
                _ => {
                    return Err(invalid(
                        "an xyuv machine needs xy_plane and uv_plane ({ from = \"bottom\"|\"top\"|\"mid\", offset = MM })".into(),
                    ))
                }
            }
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_profile_loads() {
        for (name, _) in SHIPPED {
            let p = MachineProfile::load(name).unwrap();
            assert_eq!(p.name, name);
        }
        assert!(matches!(
            MachineProfile::load("no-such-machine"),
            Err(MachineError::Unknown(_))
        ));
    }

    #[test]
    fn bad_profiles_say_what_is_wrong() {
        let e = MachineProfile::from_toml("name = \"x\"\nkind = \"xyuv\"\nfeed = 10.0\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("xy_plane"), "{e}");
        let e = MachineProfile::from_toml("name = \"x\"\nkind = \"cl\"\nfeed = -1.0\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("feed"), "{e}");
        let e = MachineProfile::from_toml("name = \"x\"\nkind = \"laser\"\nfeed = 1.0\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("m.toml"), "{e}");
        let e = MachineProfile::from_toml(
            "name = \"x\"\nkind = \"cl\"\nfeed = 1.0\nmax_taper = 95.0\n",
            "m.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("max_taper"), "{e}");
    }

    /// A taper is reached up to the profile's limit, and every taper where
    /// it sets none; every shipped profile sets one.
    #[test]
    fn a_taper_is_reached_up_to_the_profile_s_limit() {
        let text = "name = \"x\"\nkind = \"cl\"\nfeed = 1.0\n";
        let open = MachineProfile::from_toml(text, "m.toml").unwrap();
        assert!(open.reaches_taper(89.9));
        let limited =
            MachineProfile::from_toml(&format!("{text}max_taper = 30.0\n"), "m.toml").unwrap();
        assert!(limited.reaches_taper(30.0));
        assert!(!limited.reaches_taper(30.001));
        for (name, _) in SHIPPED {
            assert!(
                MachineProfile::load(name).unwrap().max_taper.is_some(),
                "{name}"
            );
        }
    }
}

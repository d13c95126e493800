//! The thickness database: the sheets of stock a user can buy.

use serde::{Deserialize, Serialize};

/// One sheet of stock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sheet {
    /// Name shown in the plan.
    pub name: String,
    /// Thickness (mm).
    pub thickness: f64,
}

/// The sheets available, thickest first.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ThicknessDb {
    sheets: Vec<Sheet>,
}

/// What is wrong with a thickness list.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StockError {
    /// No sheet at all.
    #[error("the thickness list is empty")]
    Empty,
    /// A thickness that is not a positive number of at least [`MIN_SHEET`].
    #[error("sheet {name:?}: thickness {thickness} is not a number of mm of at least {MIN_SHEET}")]
    Thickness {
        /// Sheet name.
        name: String,
        /// Its thickness.
        thickness: f64,
    },
    /// The stock file could not be read.
    #[error("stock file: {0}")]
    File(String),
}

/// Thinnest sheet accepted (mm): sheet combinations are matched to gaps in
/// micrometres.
pub const MIN_SHEET: f64 = 0.001;

/// The default database, 0.2 mm to 70 mm as in the paper's case study.
pub const DEFAULT_THICKNESSES: &[f64] = &[
    0.2, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0, 40.0,
    50.0, 60.0, 70.0,
];

#[derive(Deserialize)]
struct StockFile {
    #[serde(default)]
    sheet: Vec<Sheet>,
    #[serde(default)]
    thicknesses: Vec<f64>,
}

impl ThicknessDb {
    /// From named sheets (any order; duplicates of a thickness keep the
    /// first name).
    pub fn new(mut sheets: Vec<Sheet>) -> Result<Self, StockError> {
        if sheets.is_empty() {
            return Err(StockError::Empty);
        }
        for s in &sheets {
            if !(s.thickness >= MIN_SHEET && s.thickness.is_finite()) {
                return Err(StockError::Thickness {
                    name: s.name.clone(),
                    thickness: s.thickness,
                });
            }
        }
        sheets.sort_by(|a, b| b.thickness.total_cmp(&a.thickness));
        sheets.dedup_by(|a, b| a.thickness == b.thickness);
        Ok(Self { sheets })
    }

    /// From bare thicknesses; sheets are named by their thickness.
    pub fn from_thicknesses(ts: &[f64]) -> Result<Self, StockError> {
        Self::new(
            ts.iter()
                .map(|&t| Sheet {
                    name: format!("{t} mm"),
                    thickness: t,
                })
                .collect(),
        )
    }

    /// The paper's range, [`DEFAULT_THICKNESSES`].
    pub fn default_db() -> Self {
        Self::from_thicknesses(DEFAULT_THICKNESSES).expect("valid default thicknesses")
    }

    /// From a TOML stock file: `[[sheet]]` tables with `name` and
    /// `thickness`, and/or a `thicknesses = [..]` list.
    pub fn from_toml(text: &str) -> Result<Self, StockError> {
        let f: StockFile = toml::from_str(text).map_err(|e| StockError::File(e.to_string()))?;
        let mut sheets = f.sheet;
        sheets.extend(f.thicknesses.iter().map(|&t| Sheet {
            name: format!("{t} mm"),
            thickness: t,
        }));
        Self::new(sheets)
    }

    /// Sheets, thickest first.
    pub fn sheets(&self) -> &[Sheet] {
        &self.sheets
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stock_file_and_errors() {
        let db = ThicknessDb::from_toml(
            "thicknesses = [1.0, 5.0]\n[[sheet]]\nname = \"XPS 50\"\nthickness = 50.0\n",
        )
        .unwrap();
        let t: Vec<f64> = db.sheets().iter().map(|s| s.thickness).collect();
        assert_eq!(t, vec![50.0, 5.0, 1.0]);
        assert_eq!(db.sheets()[0].name, "XPS 50");
        assert!(matches!(
            ThicknessDb::from_thicknesses(&[]),
            Err(StockError::Empty)
        ));
        assert!(matches!(
            ThicknessDb::from_thicknesses(&[1.0, -2.0]),
            Err(StockError::Thickness { .. })
        ));
        assert!(matches!(
            ThicknessDb::from_thicknesses(&[f64::NAN]),
            Err(StockError::Thickness { .. })
        ));
        assert!(matches!(
            ThicknessDb::from_toml("thicknesses = 3"),
            Err(StockError::File(_))
        ));
    }
}

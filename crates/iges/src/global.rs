//! The Global section: delimiters, units, model-space scale and resolution.

use crate::error::{Ctx, IgesError};
use crate::params::{parse_int, parse_real, tokenize, Joined, Token};
use crate::records::{Record, DATA_COLUMNS};

/// What trusurf uses of the Global section.
#[derive(Clone, Debug, PartialEq)]
pub struct Global {
    /// Parameter delimiter (param 1, default `,`).
    pub param_delim: u8,
    /// Record delimiter (param 2, default `;`).
    pub record_delim: u8,
    /// Model-space scale (param 13): file units per real-world unit.
    pub model_scale: f64,
    /// Units flag (param 14).
    pub units_flag: i64,
    /// Units name (param 15).
    pub units_name: String,
    /// Millimetres per file unit, from the flag (or the name for flag 3).
    pub unit_mm: f64,
    /// Minimum user-intended resolution (param 19), in file units.
    pub resolution: f64,
    /// Things worth telling the user.
    pub warnings: Vec<String>,
}

/// Millimetres per unit for an IGES units flag (1 inch, 2 mm, 4 ft, 5 mile,
/// 6 m, 7 km, 8 mil, 9 micron, 10 cm, 11 microinch).
pub fn unit_mm_from_flag(flag: i64) -> Option<f64> {
    Some(match flag {
        1 => 25.4,
        2 => 1.0,
        4 => 304.8,
        5 => 1_609_344.0,
        6 => 1000.0,
        7 => 1_000_000.0,
        8 => 0.0254,
        9 => 0.001,
        10 => 10.0,
        11 => 0.0000254,
        _ => return None,
    })
}

/// Millimetres per unit for a units name (as used with flag 3).
pub fn unit_mm_from_name(name: &str) -> Option<f64> {
    Some(match name.trim().to_ascii_uppercase().as_str() {
        "IN" | "INCH" => 25.4,
        "MM" => 1.0,
        "FT" => 304.8,
        "MI" => 1_609_344.0,
        "M" => 1000.0,
        "KM" => 1_000_000.0,
        "MIL" => 0.0254,
        "UM" | "MICRON" => 0.001,
        "CM" => 10.0,
        "UIN" => 0.0000254,
        _ => return None,
    })
}

/// Reads the delimiters (params 1 and 2, either may be empty) and returns
/// them with the byte offset where parameter 3 starts.
fn delimiters(b: &[u8]) -> (u8, u8, usize) {
    let mut i = 0;
    while i < b.len() && b[i] == b' ' {
        i += 1;
    }
    let mut pdelim = b',';
    if b.len() >= i + 3 && b[i] == b'1' && (b[i + 1] == b'H' || b[i + 1] == b'h') {
        pdelim = b[i + 2];
        i += 3;
        // Skip to and over the delimiter that ends param 1.
        while i < b.len() && b[i] == b' ' {
            i += 1;
        }
        if i < b.len() && b[i] == pdelim {
            i += 1;
        }
    } else if i < b.len() && b[i] == b',' {
        i += 1;
    }
    while i < b.len() && b[i] == b' ' {
        i += 1;
    }
    let mut rdelim = b';';
    if b.len() >= i + 3 && b[i] == b'1' && (b[i + 1] == b'H' || b[i + 1] == b'h') {
        rdelim = b[i + 2];
        i += 3;
        while i < b.len() && b[i] == b' ' {
            i += 1;
        }
        if i < b.len() && (b[i] == pdelim || b[i] == rdelim) {
            i += 1;
        }
    } else if i < b.len() && b[i] == pdelim {
        i += 1;
    }
    (pdelim, rdelim, i)
}

/// Parses the Global section.
/// Millimetres per unit where a file names no unit: the inch, IGES's
/// default.
pub const DEFAULT_UNIT_MM: f64 = 25.4;

/// Parses the Global section; `units_override` (mm per file unit) replaces
/// the file's own units.
pub(crate) fn parse(
    records: &[Record<'_>],
    ctx: &Ctx<'_>,
    units_override: Option<f64>,
) -> Result<Global, IgesError> {
    let mut j = Joined::new();
    for r in records {
        j.push(r.line, r.data, DATA_COLUMNS);
    }
    let (pdelim, rdelim, start) = delimiters(&j.bytes);
    if pdelim == rdelim || pdelim == b' ' || rdelim == b' ' {
        return Err(ctx.err(
            j.first_line(),
            None,
            "parameter and record delimiters must differ and not be blank",
        ));
    }
    let mut rest = Joined::new();
    rest.push(j.first_line(), &j.bytes[start..], j.bytes.len() - start);
    // Param n (1-based) is tokens[n - 3].
    let tokens = tokenize(&rest, pdelim, rdelim, ctx, None)?;
    let get = |n: usize| -> Option<&Token> { tokens.get(n - 3) };
    let line = |n: usize| get(n).map_or(j.first_line(), |t| t.line);
    let real = |n: usize, default: f64| -> Result<f64, IgesError> {
        match get(n) {
            None => Ok(default),
            Some(t) if t.text.is_empty() => Ok(default),
            Some(t) => parse_real(&t.text).ok_or_else(|| {
                ctx.err(
                    t.line,
                    None,
                    format!("global parameter {n}: {:?} is not a number", t.text),
                )
            }),
        }
    };
    let mut warnings = Vec::new();
    let model_scale = real(13, 1.0)?;
    if !(model_scale > 0.0) {
        return Err(ctx.err(
            line(13),
            None,
            format!("model space scale {model_scale} must be positive"),
        ));
    }
    if model_scale != 1.0 {
        warnings.push(format!(
            "model space scale {model_scale}: coordinates divided by it"
        ));
    }
    let flag_token = get(14).filter(|t| !t.text.is_empty());
    let units_flag = match flag_token {
        None => 0,
        Some(t) => parse_int(&t.text).ok_or_else(|| {
            ctx.err(
                t.line,
                None,
                format!("units flag {:?} is not an integer", t.text),
            )
        })?,
    };
    let units_name = get(15)
        .map(|t| t.text.trim().to_string())
        .unwrap_or_default();
    let by_flag = unit_mm_from_flag(units_flag);
    let by_name = unit_mm_from_name(&units_name);
    let unit_mm = match (units_override, units_flag, by_flag, by_name) {
        (Some(mm), ..) => {
            warnings.push(format!(
                "units set by the user: {mm} mm per file unit (the file says flag {units_flag}, name {units_name:?})"
            ));
            mm
        }
        (None, 3, _, Some(mm)) => mm,
        (None, 3, _, None) => {
            return Err(ctx.err(
                line(15),
                None,
                format!("units flag 3 with an unknown units name {units_name:?} (give --units)"),
            ))
        }
        (None, _, Some(mm), name) => {
            if name.is_some_and(|n| n != mm) {
                warnings.push(format!(
                    "units flag {units_flag} and units name {units_name:?} disagree: the flag is used"
                ));
            }
            mm
        }
        (None, _, None, Some(mm)) => {
            warnings.push(format!(
                "unknown units flag {units_flag}: units taken from the name {units_name:?}"
            ));
            mm
        }
        (None, _, None, None) => {
            // IGES's default unit is the inch; OpenCASCADE reads such
            // files the same way.
            warnings.push(format!(
                "{} and no units name: read in inches, the IGES default (give --units to override)",
                match flag_token {
                    None => "no units flag".to_string(),
                    Some(_) => format!("units flag {units_flag}"),
                }
            ));
            DEFAULT_UNIT_MM
        }
    };
    let resolution = real(19, 0.0)?.abs();
    Ok(Global {
        param_delim: pdelim,
        record_delim: rdelim,
        model_scale,
        units_flag,
        units_name,
        unit_mm,
        resolution,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delimiter_forms() {
        assert_eq!(delimiters(b"1H,,1H;,4Habcd"), (b',', b';', 8));
        assert_eq!(delimiters(b",,4Habcd"), (b',', b';', 2));
        assert_eq!(delimiters(b"1H//1H#/4Habcd"), (b'/', b'#', 8));
        assert_eq!(delimiters(b",1H;,x"), (b',', b';', 5));
    }
}

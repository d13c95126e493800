//! IGES writer: a model's faces as rational B-spline surfaces (128), in
//! millimetres, with reals printed in the shortest form that reads back to
//! the same bits.

use trusurf_geometry::{Model, NurbsSurface};

/// Why a model could not be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WriteError {
    /// The writer does not write trimming loops yet.
    #[error("face {0} is trimmed; the writer only writes untrimmed surfaces")]
    Trimmed(usize),
    /// The writer does not write offset surfaces yet.
    #[error("face {0} is an offset surface; the writer only writes B-spline surfaces")]
    Offset(usize),
}

/// Columns of free-format data in a G line and in a P line.
const G_COLUMNS: usize = 72;
const P_COLUMNS: usize = 64;

/// An IGES real that reads back bit-for-bit.
pub fn real(x: f64) -> String {
    let s = format!("{x:E}");
    // Rust prints `4E1`; IGES readers expect a decimal point in a real.
    match s.find('E') {
        Some(i) if !s[..i].contains('.') => format!("{}.{}", &s[..i], &s[i..]),
        _ => s,
    }
}

fn hollerith(s: &str) -> String {
    format!("{}H{}", s.len(), s)
}

/// Lays parameters out in lines of `width` columns, never splitting one
/// (all parameters here are shorter than a line).
fn lay_out(params: &[String], width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    let n = params.len();
    for (i, p) in params.iter().enumerate() {
        let piece = format!("{}{}", p, if i + 1 == n { ';' } else { ',' });
        if !cur.is_empty() && cur.len() + piece.len() > width {
            lines.push(std::mem::take(&mut cur));
        }
        cur.push_str(&piece);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

fn record(data: &str, width: usize, letter: char, seq: usize) -> String {
    format!("{data:<width$}{letter}{seq:>7}\n")
}

fn surface_params(s: &NurbsSurface) -> Vec<String> {
    let (p, q) = s.degree();
    let (nu, nv) = s.control_count();
    let (ku, kv) = s.knots();
    let per = s.periodic();
    let mut v = vec![
        "128".to_string(),
        (nu - 1).to_string(),
        (nv - 1).to_string(),
        p.to_string(),
        q.to_string(),
        "0".into(),
        "0".into(),
        if s.is_rational() { "0" } else { "1" }.into(),
        (per[0] as u8).to_string(),
        (per[1] as u8).to_string(),
    ];
    v.extend(ku.iter().chain(kv).map(|&k| real(k)));
    v.extend(s.control().iter().map(|c| real(c.w)));
    for c in s.control() {
        let pt = c.truncate() / c.w;
        v.extend([real(pt.x), real(pt.y), real(pt.z)]);
    }
    let [(u0, u1), (v0, v1)] = s.domain();
    v.extend([real(u0), real(u1), real(v0), real(v1)]);
    v
}

/// One entity for [`write_raw`]: its type, form, transformation pointer,
/// subordinate switch and parameters (the entity type first is added).
#[derive(Clone, Debug)]
pub struct RawEntity {
    /// Entity type number.
    pub entity_type: u32,
    /// Form number.
    pub form: i64,
    /// DE of a 124 transformation (0 = none).
    pub transform: usize,
    /// Subordinate switch: 0 independent, 1 physically dependent, ...
    pub subordinate: u8,
    /// Parameters after the entity type, already formatted.
    pub params: Vec<String>,
}

/// The Global-section facts [`write_raw`] takes.
#[derive(Clone, Debug)]
pub struct RawGlobal<'a> {
    /// File name written in the Global section.
    pub file_name: &'a str,
    /// Start-section text.
    pub start: &'a str,
    /// IGES units flag (2 = mm, 1 = inch, ...).
    pub units_flag: i64,
    /// Units name (`MM`, `INCH`, ...).
    pub units_name: &'a str,
    /// Minimum resolution, in file units.
    pub resolution: f64,
    /// Largest coordinate value, in file units.
    pub max_coord: f64,
}

/// Writes entities as an IGES file; entity `k` gets DE `2k + 1`.
pub fn write_raw(entities: &[RawEntity], g: &RawGlobal<'_>) -> String {
    let (file_name, start) = (g.file_name, g.start);
    let mut out = String::new();
    out.push_str(&record(
        &start[..start.len().min(G_COLUMNS)],
        G_COLUMNS,
        'S',
        1,
    ));
    let global: Vec<String> = vec![
        hollerith(","),
        hollerith(";"),
        hollerith("trusurf"),
        hollerith(file_name),
        hollerith("trusurf"),
        hollerith(env!("CARGO_PKG_VERSION")),
        "32".into(),
        "308".into(),
        "15".into(),
        "308".into(),
        "15".into(),
        hollerith("trusurf"),
        real(1.0),
        g.units_flag.to_string(),
        hollerith(g.units_name),
        "1".into(),
        real(1.0),
        hollerith("20260101.000000"),
        real(g.resolution),
        real(g.max_coord),
        hollerith("trusurf"),
        hollerith("trusurf"),
        "11".into(),
        "0".into(),
    ];
    let glines = lay_out(&global, G_COLUMNS);
    for (i, l) in glines.iter().enumerate() {
        out.push_str(&record(l, G_COLUMNS, 'G', i + 1));
    }
    let mut dir = String::new();
    let mut par = String::new();
    let mut pseq = 1;
    for (k, e) in entities.iter().enumerate() {
        let de = 2 * k + 1;
        let mut params = vec![e.entity_type.to_string()];
        params.extend(e.params.iter().cloned());
        let lines = lay_out(&params, P_COLUMNS);
        let status = format!("00{:02}0000", e.subordinate);
        dir.push_str(&format!(
            "{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}D{:>7}\n",
            e.entity_type, pseq, 0, 0, 0, 0, e.transform, 0, status, de
        ));
        dir.push_str(&format!(
            "{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}D{:>7}\n",
            e.entity_type,
            0,
            0,
            lines.len(),
            e.form,
            "",
            "",
            "",
            0,
            de + 1
        ));
        for l in &lines {
            par.push_str(&format!("{l:<64}{de:>8}P{pseq:>7}\n"));
            pseq += 1;
        }
    }
    out.push_str(&dir);
    out.push_str(&par);
    let t = format!(
        "S{:>7}G{:>7}D{:>7}P{:>7}",
        1,
        glines.len(),
        2 * entities.len(),
        pseq - 1
    );
    out.push_str(&record(&t, G_COLUMNS, 'T', 1));
    out
}

/// The parameters of a 128 entity for a surface.
pub fn surface_entity(s: &NurbsSurface) -> RawEntity {
    RawEntity {
        entity_type: 128,
        form: 0,
        transform: 0,
        subordinate: 0,
        params: surface_params(s)[1..].to_vec(),
    }
}

/// Writes the model's faces as IGES 5.3 text (untrimmed 128 surfaces).
pub fn write_model(model: &Model, file_name: &str) -> Result<String, WriteError> {
    if let Some(i) = model.faces.iter().position(|f| f.is_trimmed()) {
        return Err(WriteError::Trimmed(i));
    }
    if let Some(i) = model
        .faces
        .iter()
        .position(|f| f.surface.offset_distance() != 0.0)
    {
        return Err(WriteError::Offset(i));
    }
    let start = format!(
        "trusurf {} {}",
        env!("CARGO_PKG_VERSION"),
        model.info.source
    );
    let bbox = model.bbox();
    let max_coord = bbox.min.abs().max(bbox.max.abs()).max_element();
    let entities: Vec<RawEntity> = model
        .faces
        .iter()
        .map(|f| surface_entity(&f.surface))
        .collect();
    Ok(write_raw(
        &entities,
        &RawGlobal {
            file_name,
            start: &start,
            units_flag: 2,
            units_name: "MM",
            resolution: model.info.resolution_mm.max(1e-9),
            max_coord: if max_coord.is_finite() {
                max_coord
            } else {
                0.0
            },
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_read_back_exactly() {
        for x in [
            0.0,
            1.0,
            -40.0,
            0.1,
            1.0 / 3.0,
            std::f64::consts::TAU,
            1e-300,
            -2.5e17,
        ] {
            let s = real(x);
            assert!(s.contains('.'), "{s}");
            assert_eq!(crate::parse_real(&s).unwrap().to_bits(), x.to_bits(), "{s}");
        }
    }
}

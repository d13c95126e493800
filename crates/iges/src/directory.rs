//! Directory entries: two 80-column lines of ten 8-column fields each.

use crate::error::{Ctx, EntityRef, IgesError};
use crate::records::{field, Record};

/// One directory entry.
#[derive(Clone, Debug, PartialEq)]
pub struct DirEntry {
    /// Sequence number of its first line (odd).
    pub de: usize,
    /// File line of its first line.
    pub line: usize,
    /// Entity type number.
    pub entity_type: u32,
    /// Pointer to the first parameter data line (P sequence number).
    pub param_start: usize,
    /// Number of parameter data lines.
    pub param_lines: usize,
    /// DE of the transformation matrix (0 = none).
    pub transform: usize,
    /// Blank status (0 visible, 1 blanked).
    pub blank: u8,
    /// Subordinate switch (0 independent, 1 physically, 2 logically
    /// dependent, 3 both).
    pub subordinate: u8,
    /// Entity use flag.
    pub use_flag: u8,
    /// Hierarchy flag.
    pub hierarchy: u8,
    /// Form number.
    pub form: i64,
}

impl DirEntry {
    /// Reference used in error messages.
    pub fn entity_ref(&self) -> EntityRef {
        EntityRef {
            de: self.de,
            entity_type: self.entity_type,
        }
    }
}

fn int_field(
    data: &[u8],
    k: usize,
    line: usize,
    what: &str,
    ctx: &Ctx<'_>,
) -> Result<i64, IgesError> {
    let f = field(data, 8 * k, 8 * k + 8);
    let s = String::from_utf8_lossy(f);
    let s = s.trim();
    if s.is_empty() {
        return Ok(0);
    }
    s.parse::<i64>().map_err(|_| {
        ctx.err(
            line,
            None,
            format!(
                "directory field {what} (columns {}-{}): {s:?} is not an integer",
                8 * k + 1,
                8 * k + 8
            ),
        )
    })
}

fn status_digits(data: &[u8]) -> [u8; 4] {
    let f = field(data, 64, 72);
    let mut digits = [0u8; 8];
    // Right-justified; blanks are zeros.
    let off = 8 - f.len();
    for (i, &c) in f.iter().enumerate() {
        digits[off + i] = if c.is_ascii_digit() { c - b'0' } else { 0 };
    }
    [
        digits[0] * 10 + digits[1],
        digits[2] * 10 + digits[3],
        digits[4] * 10 + digits[5],
        digits[6] * 10 + digits[7],
    ]
}

/// Parses all directory entries (pairs of D lines).
pub(crate) fn parse(records: &[Record<'_>], ctx: &Ctx<'_>) -> Result<Vec<DirEntry>, IgesError> {
    let mut out = Vec::with_capacity(records.len() / 2);
    for (k, pair) in records.chunks_exact(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        let de = 2 * k + 1;
        let t = int_field(a.data, 0, a.line, "entity type", ctx)?;
        let t2 = int_field(b.data, 0, b.line, "entity type", ctx)?;
        if t != t2 {
            return Err(ctx.err(b.line, None, format!("directory entry {de}: entity type {t} on the first line but {t2} on the second")));
        }
        if !(0..=100_000).contains(&t) {
            return Err(ctx.err(
                a.line,
                None,
                format!("directory entry {de}: entity type {t} is not valid"),
            ));
        }
        let param_start = int_field(a.data, 1, a.line, "parameter data pointer", ctx)?;
        let transform = int_field(a.data, 6, a.line, "transformation matrix", ctx)?;
        let param_lines = int_field(b.data, 3, b.line, "parameter line count", ctx)?;
        let form = int_field(b.data, 4, b.line, "form number", ctx)?;
        if param_start < 0 || param_lines < 0 || transform < 0 {
            return Err(ctx.err(
                a.line,
                None,
                format!("directory entry {de}: negative pointer or count"),
            ));
        }
        let [blank, subordinate, use_flag, hierarchy] = status_digits(a.data);
        out.push(DirEntry {
            de,
            line: a.line,
            entity_type: t as u32,
            param_start: param_start as usize,
            param_lines: param_lines as usize,
            transform: transform as usize,
            blank,
            subordinate,
            use_flag,
            hierarchy,
            form,
        });
    }
    Ok(out)
}

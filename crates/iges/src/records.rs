//! The fixed-format records of an IGES file: 80 columns, the section
//! letter in column 73, a sequence number in columns 74-80.
//!
//! Tolerated: CRLF, CR-only and LF line ends, lines shorter than 80
//! columns (trailing spaces stripped; the section letter is then found
//! before the trailing sequence number), a trailing 0x1A (DOS end of
//! file), and files written with no line breaks at all (the records run on
//! one line: split at every 80 columns, with a warning).

use crate::error::{Ctx, IgesError};

/// Columns of data before the section letter.
pub const DATA_COLUMNS: usize = 72;
/// Columns of parameter data in a P line (65-72 hold the DE back pointer).
pub const PARAM_COLUMNS: usize = 64;

/// One record.
#[derive(Clone, Debug)]
pub struct Record<'a> {
    /// 1-based line number in the file.
    pub line: usize,
    /// Columns 1-72 (may be shorter when the line was stripped).
    pub data: &'a [u8],
}

/// The records of each section, in file order.
#[derive(Debug, Default)]
pub struct Sections<'a> {
    /// Start section.
    pub start: Vec<Record<'a>>,
    /// Global section.
    pub global: Vec<Record<'a>>,
    /// Directory entry section.
    pub directory: Vec<Record<'a>>,
    /// Parameter data section.
    pub parameter: Vec<Record<'a>>,
    /// Whether a terminate record was seen.
    pub terminated: bool,
    /// What was tolerated on the way.
    pub warnings: Vec<String>,
}

/// Columns of one record.
pub const RECORD_COLUMNS: usize = 80;

/// True when a line holds several 80-column records run together (a file
/// written without line breaks): every 80th column from 73 on holds a
/// section letter followed by a 7-column sequence number.
fn runs_records_together(line: &[u8]) -> bool {
    if line.len() < 2 * RECORD_COLUMNS {
        return false;
    }
    line.chunks(RECORD_COLUMNS).all(|rec| {
        rec.len() <= DATA_COLUMNS
            || (b"SGDPT".contains(&rec[DATA_COLUMNS])
                && rec[DATA_COLUMNS + 1..]
                    .iter()
                    .all(|c| c.is_ascii_digit() || *c == b' '))
    }) && line.len() > DATA_COLUMNS
}

/// Splits bytes into lines on `\r\n`, `\n` or `\r`; a line holding several
/// records run together is split into its 80-column records.
fn records<'a>(bytes: &'a [u8], warnings: &mut Vec<String>) -> Vec<&'a [u8]> {
    let mut out = Vec::new();
    for line in lines(bytes) {
        if runs_records_together(line) {
            if warnings.is_empty() {
                warnings.push(format!(
                    "records are not separated by line breaks: split every {RECORD_COLUMNS} columns"
                ));
            }
            out.extend(line.chunks(RECORD_COLUMNS));
        } else {
            out.push(line);
        }
    }
    out
}

/// Splits bytes into lines on `\r\n`, `\n` or `\r`.
fn lines(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
    let mut rest = bytes;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let end = rest.iter().position(|&b| b == b'\n' || b == b'\r');
        let (line, next) = match end {
            Some(i) => {
                let skip = if rest[i] == b'\r' && rest.get(i + 1) == Some(&b'\n') {
                    2
                } else {
                    1
                };
                (&rest[..i], &rest[i + skip..])
            }
            None => (rest, &rest[rest.len()..]),
        };
        rest = next;
        Some(line)
    })
}

/// Finds the section letter of a line shorter than 73 columns: the letter
/// just before a trailing sequence number (digits, maybe padded by spaces).
fn short_line_letter(line: &[u8]) -> Option<usize> {
    let mut i = line.len();
    while i > 0 && line[i - 1] == b' ' {
        i -= 1;
    }
    let digits_end = i;
    while i > 0 && line[i - 1].is_ascii_digit() {
        i -= 1;
    }
    if i == digits_end {
        return None;
    }
    while i > 0 && line[i - 1] == b' ' {
        i -= 1;
    }
    if i > 0 && b"SGDPT".contains(&line[i - 1]) {
        Some(i - 1)
    } else {
        None
    }
}

/// Splits a file into its sections.
pub(crate) fn split<'a>(bytes: &'a [u8], ctx: &Ctx<'_>) -> Result<Sections<'a>, IgesError> {
    let end = bytes
        .iter()
        .rposition(|&b| b != 0x1A && b != b'\n' && b != b'\r' && b != b' ');
    let bytes = match end {
        Some(e) => &bytes[..=e],
        None => return Err(ctx.err(0, None, "the file is empty")),
    };
    let mut s = Sections::default();
    let order = b"SGDPT";
    let mut last = 0usize;
    let mut warnings = Vec::new();
    let recs = records(bytes, &mut warnings);
    s.warnings = warnings;
    for (idx, raw) in recs.into_iter().enumerate() {
        let line_no = idx + 1;
        if raw.iter().all(|&b| b == b' ' || b == 0x1A) {
            continue;
        }
        let trailer_ok = |p: usize| {
            raw[p + 1..]
                .iter()
                .all(|c| c.is_ascii_digit() || *c == b' ')
        };
        let pos = if raw.len() > DATA_COLUMNS
            && b"SGDPT".contains(&raw[DATA_COLUMNS])
            && trailer_ok(DATA_COLUMNS)
        {
            DATA_COLUMNS
        } else if let Some(p) = short_line_letter(raw) {
            p
        } else if raw.len() > DATA_COLUMNS {
            DATA_COLUMNS
        } else {
            return Err(ctx.err(
                line_no,
                None,
                "no section letter in column 73 (is this an IGES file?)",
            ));
        };
        let letter = raw[pos];
        let Some(rank) = order.iter().position(|&c| c == letter) else {
            let msg = match letter {
                b'B' | b'C' | b'F' => "binary or compressed IGES is not supported".to_string(),
                c => format!("unknown section letter {:?} in column 73", c as char),
            };
            return Err(ctx.err(line_no, None, msg));
        };
        if rank < last {
            return Err(ctx.err(
                line_no,
                None,
                format!(
                    "section {} after section {}",
                    letter as char, order[last] as char
                ),
            ));
        }
        last = rank;
        let rec = Record {
            line: line_no,
            data: &raw[..pos],
        };
        match letter {
            b'S' => s.start.push(rec),
            b'G' => s.global.push(rec),
            b'D' => s.directory.push(rec),
            b'P' => s.parameter.push(rec),
            _ => s.terminated = true,
        }
    }
    if s.global.is_empty() {
        return Err(ctx.err(
            0,
            None,
            "no global section (G lines): not an IGES file, or truncated",
        ));
    }
    if s.directory.len() % 2 != 0 {
        let line = s.directory.last().map_or(0, |r| r.line);
        return Err(ctx.err(
            line,
            None,
            "directory section has an odd number of lines (truncated entry)",
        ));
    }
    Ok(s)
}

/// Columns `a..b` (0-based, end exclusive) of a record, blank-padded.
pub(crate) fn field(data: &[u8], a: usize, b: usize) -> &[u8] {
    if a >= data.len() {
        &[]
    } else {
        &data[a..b.min(data.len())]
    }
}

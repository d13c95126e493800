//! Free-format parameter data (Global and Parameter Data sections):
//! parameters split by the parameter delimiter, ended by the record
//! delimiter, Hollerith strings `nH...` that may hold delimiters and run
//! across lines, and reals such as `1.`, `.5`, `-1.0D-3`.

use crate::error::{Ctx, EntityRef, IgesError};

/// One parameter as written.
#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    /// Its text with blanks removed (the string itself for Hollerith).
    pub text: String,
    /// True for a Hollerith string.
    pub hollerith: bool,
    /// 1-based file line where it starts.
    pub line: usize,
}

/// Concatenated text of several records with the line each byte came from.
pub(crate) struct Joined {
    pub bytes: Vec<u8>,
    starts: Vec<(usize, usize)>, // (offset, line)
}

impl Joined {
    pub fn new() -> Self {
        Self {
            bytes: Vec::new(),
            starts: Vec::new(),
        }
    }
    /// Appends `width` columns of `data` (blank-padded, so stripped lines
    /// keep Hollerith strings that run to the end of the field intact).
    pub fn push(&mut self, line: usize, data: &[u8], width: usize) {
        self.starts.push((self.bytes.len(), line));
        let take = data.len().min(width);
        self.bytes.extend_from_slice(&data[..take]);
        self.bytes.extend(std::iter::repeat_n(b' ', width - take));
    }
    fn line_at(&self, pos: usize) -> usize {
        let i = self.starts.partition_point(|&(o, _)| o <= pos);
        self.starts.get(i.saturating_sub(1)).map_or(0, |s| s.1)
    }
    pub fn first_line(&self) -> usize {
        self.starts.first().map_or(0, |s| s.1)
    }
}

/// Splits joined text into parameters up to the record delimiter.
pub(crate) fn tokenize(
    j: &Joined,
    pdelim: u8,
    rdelim: u8,
    ctx: &Ctx<'_>,
    entity: Option<EntityRef>,
) -> Result<Vec<Token>, IgesError> {
    let b = &j.bytes;
    let mut out = Vec::new();
    let mut i = 0;
    loop {
        // Skip leading blanks.
        while i < b.len() && b[i] == b' ' {
            i += 1;
        }
        if i >= b.len() {
            // No record delimiter: accept what was read (many writers are
            // sloppy here), the caller checks counts.
            return Ok(out);
        }
        let start = i;
        let line = j.line_at(start);
        // Hollerith: digits then H.
        let mut k = i;
        while k < b.len() && b[k].is_ascii_digit() {
            k += 1;
        }
        if k > i && k < b.len() && (b[k] == b'H' || b[k] == b'h') {
            let n: usize = std::str::from_utf8(&b[i..k])
                .ok()
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| ctx.err(line, entity, "bad Hollerith length"))?;
            let s0 = k + 1;
            let s1 = s0.checked_add(n).filter(|&e| e <= b.len()).ok_or_else(|| {
                ctx.err(
                    line,
                    entity,
                    format!("Hollerith string of {n} characters runs past the end of the data"),
                )
            })?;
            out.push(Token {
                text: String::from_utf8_lossy(&b[s0..s1]).into_owned(),
                hollerith: true,
                line,
            });
            i = s1;
            while i < b.len() && b[i] == b' ' {
                i += 1;
            }
            if i >= b.len() {
                return Ok(out);
            }
            let d = b[i];
            i += 1;
            if d == rdelim {
                return Ok(out);
            }
            if d != pdelim {
                return Err(ctx.err(
                    j.line_at(i - 1),
                    entity,
                    format!(
                        "expected a delimiter after a Hollerith string, found {:?}",
                        d as char
                    ),
                ));
            }
            continue;
        }
        while i < b.len() && b[i] != pdelim && b[i] != rdelim {
            i += 1;
        }
        let text: String = String::from_utf8_lossy(&b[start..i])
            .chars()
            .filter(|c| *c != ' ')
            .collect();
        out.push(Token {
            text,
            hollerith: false,
            line,
        });
        if i >= b.len() || b[i] == rdelim {
            return Ok(out);
        }
        i += 1;
    }
}

/// Parses an IGES real: `1.`, `.5`, `1.0E3`, `1.0D-3`; rejects NaN and
/// infinities.
pub fn parse_real(s: &str) -> Option<f64> {
    if s.is_empty() {
        return Some(0.0);
    }
    let ok = s
        .bytes()
        .all(|c| c.is_ascii_digit() || matches!(c, b'.' | b'+' | b'-' | b'E' | b'e' | b'D' | b'd'));
    if !ok {
        return None;
    }
    let t: String = s
        .chars()
        .map(|c| if c == 'D' || c == 'd' { 'E' } else { c })
        .collect();
    let v: f64 = t.parse().ok()?;
    v.is_finite().then_some(v)
}

/// Parses an IGES integer (also accepts an integral real such as `2.`).
pub fn parse_int(s: &str) -> Option<i64> {
    if s.is_empty() {
        return Some(0);
    }
    if let Ok(v) = s.parse::<i64>() {
        return Some(v);
    }
    let r = parse_real(s)?;
    (r.fract() == 0.0 && r.abs() < 9.0e15).then_some(r as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(s: &str) -> Vec<Token> {
        let mut j = Joined::new();
        for (i, chunk) in s.as_bytes().chunks(20).enumerate() {
            j.push(i + 1, chunk, 20);
        }
        tokenize(&j, b',', b';', &Ctx { file: "t" }, None).unwrap()
    }

    #[test]
    fn reals_in_all_spellings() {
        assert_eq!(parse_real("1."), Some(1.0));
        assert_eq!(parse_real(".5"), Some(0.5));
        assert_eq!(parse_real("-1.0D-3"), Some(-1e-3));
        assert_eq!(parse_real("2.5E+02"), Some(250.0));
        assert_eq!(parse_real("NaN"), None);
        assert_eq!(parse_real("inf"), None);
        assert_eq!(parse_real("1e999"), None);
        assert_eq!(parse_int("3."), Some(3));
        assert_eq!(parse_int("3.5"), None);
    }

    #[test]
    fn hollerith_holds_delimiters_and_spans_lines() {
        // 20-column records: the Hollerith string crosses a record boundary.
        let t = toks("128,12Hab,;cd  efgh,7;");
        assert_eq!(t.len(), 3);
        assert_eq!(t[1].text, "ab,;cd  efgh");
        assert!(t[1].hollerith);
        assert_eq!(t[2].text, "7");
        let t = toks(",,1.5;ignored");
        assert_eq!(t.len(), 3);
        assert_eq!(t[2].text, "1.5");
    }
}

//! Byte-level mutations of model files, for fuzzing the reader and the
//! pipeline behind it, and a small deterministic generator of them.

/// One mutation of a file's bytes, positions as fractions of its length.
#[derive(Clone, Debug)]
pub enum Mutation {
    /// Set one byte.
    Flip {
        /// Where.
        at: f64,
        /// The new byte.
        byte: u8,
    },
    /// Remove the line holding that position.
    CutLine {
        /// Where.
        at: f64,
    },
    /// Repeat that line.
    RepeatLine {
        /// Where.
        at: f64,
    },
    /// Cut the file there.
    Truncate {
        /// Where.
        at: f64,
    },
    /// Replace the next number with `NUMBERS[with]`.
    Number {
        /// Where.
        at: f64,
        /// Which replacement.
        with: usize,
    },
}

/// Replacement numbers: edge values a reader must survive.
pub const NUMBERS: &[&str] = &[
    "0",
    "-1",
    "1",
    "2",
    "31",
    "-7",
    "1000000000000",
    "99999999",
    "1.0E308",
    "-1.0E308",
    "NaN",
    "1.0D",
    ".",
    "3H",
    "999H",
    "0.0",
    "-0.0",
    "1E-320",
];

/// Applies a mutation in place.
pub fn apply(data: &mut Vec<u8>, m: &Mutation) {
    let n = data.len();
    if n == 0 {
        return;
    }
    let pos = |at: f64| ((at * n as f64) as usize).min(n - 1);
    let line_bounds = |p: usize, d: &[u8]| {
        let s = d[..p]
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |i| i + 1);
        let e = d[p..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(d.len(), |i| p + i + 1);
        (s, e)
    };
    match *m {
        Mutation::Flip { at, byte } => data[pos(at)] = byte,
        Mutation::CutLine { at } => {
            let (s, e) = line_bounds(pos(at), data);
            data.drain(s..e);
        }
        Mutation::RepeatLine { at } => {
            let (s, e) = line_bounds(pos(at), data);
            let line = data[s..e].to_vec();
            data.splice(e..e, line);
        }
        Mutation::Truncate { at } => data.truncate(pos(at)),
        Mutation::Number { at, with } => {
            let p = pos(at);
            if let Some(off) = data[p..].iter().position(|b| b.is_ascii_digit()) {
                let s = p + off;
                let e = data[s..]
                    .iter()
                    .position(|b| !(b.is_ascii_digit() || *b == b'.' || *b == b'E'))
                    .map_or(data.len(), |i| s + i);
                data.splice(s..e, NUMBERS[with].bytes());
            }
        }
    }
}

/// A deterministic stream of mutations (xorshift64*), for tests that need
/// the same cases on every run.
pub struct Mutator(u64);

impl Mutator {
    /// A stream from a non-zero seed.
    pub fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }

    fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The next mutation; `Number` replacements half of the time, since
    /// they reach furthest into a file that still parses.
    pub fn next_mutation(&mut self) -> Mutation {
        let at = self.unit();
        match self.next_u64() % 8 {
            0 => Mutation::Flip {
                at,
                byte: (self.next_u64() & 0xff) as u8,
            },
            1 => Mutation::CutLine { at },
            2 => Mutation::RepeatLine { at },
            3 => Mutation::Truncate { at },
            _ => Mutation::Number {
                at,
                with: (self.next_u64() % NUMBERS.len() as u64) as usize,
            },
        }
    }
}

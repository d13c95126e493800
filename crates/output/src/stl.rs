//! The layered part as built, as an STL mesh: each layer a closed solid,
//! its bottom and top outlines (the ruling ends) joined by the ruled strips
//! between neighbouring rulings, the outlines capped (holes and all).

use std::path::Path;

use glam::{DVec2, DVec3};

/// One layer as built: each loop's rulings as (bottom end, top end), outer
/// loops counter-clockwise seen from above, holes clockwise.
#[derive(Clone, Debug, Default)]
pub struct LayerSolid {
    /// The loops of ruling ends.
    pub loops: Vec<Vec<(DVec3, DVec3)>>,
}

/// A triangle mesh (outward normals by the right-hand rule).
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertices.
    pub vertices: Vec<DVec3>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// The enclosed volume (divergence theorem; positive for outward
    /// normals).
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// Appends the closed solid of one layer.
    pub fn add_layer(&mut self, layer: &LayerSolid) {
        let mut bottom_rings = Vec::new();
        let mut top_rings = Vec::new();
        for l in layer.loops.iter().filter(|l| l.len() >= 3) {
            let first = self.vertices.len() as u32;
            let n = l.len() as u32;
            for &(b, _) in l {
                self.vertices.push(b);
            }
            for &(_, t) in l {
                self.vertices.push(t);
            }
            // The ruled strips: (b_i, b_i+1, t_i+1) and (b_i, t_i+1, t_i).
            for i in 0..n {
                let j = (i + 1) % n;
                let (bi, bj, ti, tj) = (first + i, first + j, first + n + i, first + n + j);
                self.triangles.push([bi, bj, tj]);
                self.triangles.push([bi, tj, ti]);
            }
            bottom_rings.push((first..first + n).collect::<Vec<u32>>());
            top_rings.push((first + n..first + 2 * n).collect::<Vec<u32>>());
        }
        // The caps: the top seen from above keeps the loops' turn, the
        // bottom is turned over.
        for tri in cap(&self.vertices, &top_rings) {
            self.triangles.push(tri);
        }
        for [a, b, c] in cap(&self.vertices, &bottom_rings) {
            self.triangles.push([a, c, b]);
        }
    }

    /// Binary STL, written to a temporary file beside `path` and renamed.
    pub fn write_stl(&self, path: &Path, name: &str) -> std::io::Result<()> {
        crate::files::write_atomic(path, &self.stl_bytes(name))
    }

    /// Binary STL (`name` in its header).
    pub fn stl_bytes(&self, name: &str) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(84 + 50 * self.triangles.len());
        let mut header = [0u8; 80];
        let title = format!("trusurf layered part: {name}");
        let t = title.as_bytes();
        header[..t.len().min(80)].copy_from_slice(&t[..t.len().min(80)]);
        bytes.extend_from_slice(&header);
        bytes.extend_from_slice(&(self.triangles.len() as u32).to_le_bytes());
        for tri in &self.triangles {
            let [a, b, c] = tri.map(|i| self.vertices[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            for v in [n, a, b, c] {
                for x in [v.x, v.y, v.z] {
                    bytes.extend_from_slice(&(x as f32).to_le_bytes());
                }
            }
            bytes.extend_from_slice(&0u16.to_le_bytes());
        }
        bytes
    }
}

/// The layered part as built: each layer's rulings as cut (from
/// `trusurf_slicer::Planner::cut`) closed into a solid.
pub fn layered_part(cut: &[trusurf_slicer::CutLayer]) -> Mesh {
    let mut mesh = Mesh::default();
    for c in cut {
        let r = &c.rulings;
        let loops = r
            .loops
            .iter()
            .enumerate()
            .filter_map(|(li, lp)| {
                (0..lp.len())
                    .map(|k| r.ends(li, k))
                    .collect::<Option<Vec<_>>>()
            })
            .collect();
        mesh.add_layer(&LayerSolid { loops });
    }
    mesh
}

/// Signed area (counter-clockwise positive) of a ring.
fn ring_area(v: &[DVec3], ring: &[u32]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|k| {
            let (a, b) = (v[ring[k] as usize], v[ring[(k + 1) % n] as usize]);
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        * 0.5
}

/// Triangles (counter-clockwise seen from above) covering the region of
/// the rings (outer rings counter-clockwise, holes clockwise): each hole is
/// bridged into the outer ring that contains it, then ears are clipped.
fn cap(v: &[DVec3], rings: &[Vec<u32>]) -> Vec<[u32; 3]> {
    let xy = |i: u32| v[i as usize].truncate();
    let (mut outers, holes): (Vec<Vec<u32>>, Vec<Vec<u32>>) =
        rings.iter().cloned().partition(|r| ring_area(v, r) >= 0.0);
    // Holes from the rightmost first, each into the outer ring that holds
    // its rightmost vertex (the even-odd test).
    let mut holes: Vec<Vec<u32>> = holes;
    let right = |r: &[u32]| {
        r.iter()
            .copied()
            .max_by(|&a, &b| xy(a).x.total_cmp(&xy(b).x))
            .unwrap_or(0)
    };
    holes.sort_by(|a, b| xy(right(b)).x.total_cmp(&xy(right(a)).x));
    for h in holes {
        let m = right(&h);
        let q = xy(m);
        let Some(o) = outers.iter_mut().find(|o| contains(v, o, q)) else {
            continue;
        };
        // The visible vertex of the outer ring: the nearest to q to its
        // right whose segment to q crosses no edge of the ring.
        let mut best: Option<(f64, usize)> = None;
        for (k, &p) in o.iter().enumerate() {
            let d = xy(p) - q;
            if d.x < 0.0 {
                continue;
            }
            let len = d.length();
            if best.is_some_and(|b| len >= b.0) {
                continue;
            }
            if !blocked(v, o, q, xy(p), p) && !blocked(v, &h, q, xy(p), m) {
                best = Some((len, k));
            }
        }
        let Some((_, k)) = best else {
            continue;
        };
        let start = h.iter().position(|&x| x == m).unwrap_or(0);
        let mut merged = Vec::with_capacity(o.len() + h.len() + 2);
        merged.extend_from_slice(&o[..=k]);
        merged.extend(h[start..].iter().chain(&h[..start]));
        merged.push(m);
        merged.push(o[k]);
        merged.extend_from_slice(&o[k + 1..]);
        *o = merged;
    }
    let mut out = Vec::new();
    for o in outers {
        ear_clip(v, o, &mut out);
    }
    out
}

/// True when the segment `a-b` properly crosses an edge of `ring` not
/// ending at vertex `skip`.
fn blocked(v: &[DVec3], ring: &[u32], a: DVec2, b: DVec2, skip: u32) -> bool {
    let n = ring.len();
    (0..n).any(|k| {
        let (i, j) = (ring[k], ring[(k + 1) % n]);
        if i == skip || j == skip {
            return false;
        }
        let (c, d) = (v[i as usize].truncate(), v[j as usize].truncate());
        let o = |p: DVec2, q: DVec2, r: DVec2| (q - p).perp_dot(r - p);
        let (d1, d2) = (o(a, b, c), o(a, b, d));
        let (d3, d4) = (o(c, d, a), o(c, d, b));
        d1 * d2 < 0.0 && d3 * d4 < 0.0
    })
}

/// Even-odd inside test of `q` against a ring.
fn contains(v: &[DVec3], ring: &[u32], q: DVec2) -> bool {
    let n = ring.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (
            v[ring[k] as usize].truncate(),
            v[ring[(k + 1) % n] as usize].truncate(),
        );
        if (a.y > q.y) != (b.y > q.y) {
            let x = a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if x > q.x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Ear clipping of a counter-clockwise polygon (possibly with bridges:
/// repeated vertices) into counter-clockwise triangles. Where no proper
/// ear is left (rounding, a self-touching outline) the most convex
/// corner is cut, so the cap always closes the solid.
fn ear_clip(v: &[DVec3], mut poly: Vec<u32>, out: &mut Vec<[u32; 3]>) {
    let xy = |i: u32| v[i as usize].truncate();
    let cross = |a: u32, b: u32, c: u32| (xy(b) - xy(a)).perp_dot(xy(c) - xy(a));
    let mut guard = 0usize;
    while poly.len() > 3 {
        let n = poly.len();
        let mut cut = None;
        for k in 0..n {
            let (a, b, c) = (poly[(k + n - 1) % n], poly[k], poly[(k + 1) % n]);
            if cross(a, b, c) <= 0.0 {
                continue;
            }
            let (pa, pb, pc) = (xy(a), xy(b), xy(c));
            let inside = poly.iter().any(|&p| {
                if p == a || p == b || p == c {
                    return false;
                }
                let q = xy(p);
                (pb - pa).perp_dot(q - pa) > 0.0
                    && (pc - pb).perp_dot(q - pb) > 0.0
                    && (pa - pc).perp_dot(q - pc) > 0.0
            });
            if !inside {
                cut = Some(k);
                break;
            }
        }
        let k = cut.unwrap_or_else(|| {
            (0..n)
                .max_by(|&x, &y| {
                    let c = |k: usize| cross(poly[(k + n - 1) % n], poly[k], poly[(k + 1) % n]);
                    c(x).total_cmp(&c(y))
                })
                .unwrap_or(0)
        });
        out.push([poly[(k + n - 1) % n], poly[k], poly[(k + 1) % n]]);
        poly.remove(k);
        guard += 1;
        if guard > 10_000_000 {
            break;
        }
    }
    if poly.len() == 3 {
        out.push([poly[0], poly[1], poly[2]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square ring `[-s, s]^2` at height z, counter-clockwise or not.
    fn square(s: f64, z: f64, ccw: bool) -> Vec<DVec3> {
        let mut r = vec![
            DVec3::new(-s, -s, z),
            DVec3::new(s, -s, z),
            DVec3::new(s, s, z),
            DVec3::new(-s, s, z),
        ];
        if !ccw {
            r.reverse();
        }
        r
    }

    #[test]
    fn a_square_frame_is_closed_with_its_volume() {
        // A 10 x 10 x 2 block with a 4 x 4 hole through it.
        let zip = |a: Vec<DVec3>, b: Vec<DVec3>| a.into_iter().zip(b).collect::<Vec<_>>();
        let layer = LayerSolid {
            loops: vec![
                zip(square(5.0, 0.0, true), square(5.0, 2.0, true)),
                zip(square(2.0, 0.0, false), square(2.0, 2.0, false)),
            ],
        };
        let mut m = Mesh::default();
        m.add_layer(&layer);
        assert!(
            (m.volume() - 2.0 * (100.0 - 16.0)).abs() < 1e-9,
            "{}",
            m.volume()
        );
        // Every edge in exactly two triangles, once each way.
        let mut edges = std::collections::HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1, "edge {a}-{b} used {n} times one way");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}-{b} has no twin");
        }
    }
}

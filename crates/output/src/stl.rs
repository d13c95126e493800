//! The layered part as built, as an STL mesh: each layer a closed solid,
//! its bottom and top outlines (the ruling ends) joined by the ruled strips
//! between neighbouring rulings, the outlines capped (holes and all).

use std::io::Write;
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
        crate::files::write_atomic_with(path, |w| self.write_stl_to(w, name))
    }

    /// Binary STL (`name` in its header).
    pub fn stl_bytes(&self, name: &str) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(84 + 50 * self.triangles.len());
        // (Writing into a Vec does not fail.)
        let _ = self.write_stl_to(&mut bytes, name);
        bytes
    }

    /// Binary STL (`name` in its header) into `w`, triangle by triangle.
    pub fn write_stl_to(&self, w: &mut dyn Write, name: &str) -> std::io::Result<()> {
        let mut header = [0u8; 80];
        let title = format!("trusurf layered part: {name}");
        let t = title.as_bytes();
        header[..t.len().min(80)].copy_from_slice(&t[..t.len().min(80)]);
        w.write_all(&header)?;
        w.write_all(&(self.triangles.len() as u32).to_le_bytes())?;
        let mut record = [0u8; 50];
        for tri in &self.triangles {
            let [a, b, c] = tri.map(|i| self.vertices[i as usize]);
            let n = (b - a).cross(c - a).normalize_or_zero();
            let mut at = 0;
            for v in [n, a, b, c] {
                for x in [v.x, v.y, v.z] {
                    record[at..at + 4].copy_from_slice(&(x as f32).to_le_bytes());
                    at += 4;
                }
            }
            record[48..50].copy_from_slice(&0u16.to_le_bytes());
            w.write_all(&record)?;
        }
        Ok(())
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
///
/// The polygon is a linked ring, searched on from the last ear cut, and a
/// candidate ear is tested only against the reflex corners (no other
/// vertex can lie inside it first), which only become fewer as ears are
/// cut: near linear for the mostly convex outlines of a layer.
fn ear_clip(v: &[DVec3], poly: Vec<u32>, out: &mut Vec<[u32; 3]>) {
    let xy = |i: u32| v[i as usize].truncate();
    let n = poly.len();
    if n < 3 {
        return;
    }
    let mut next: Vec<usize> = (0..n).map(|k| (k + 1) % n).collect();
    let mut prev: Vec<usize> = (0..n).map(|k| (k + n - 1) % n).collect();
    let corner = |prev: &[usize], next: &[usize], k: usize| {
        let (a, b, c) = (xy(poly[prev[k]]), xy(poly[k]), xy(poly[next[k]]));
        (b - a).perp_dot(c - a)
    };
    let mut is_reflex: Vec<bool> = (0..n).map(|k| corner(&prev, &next, k) <= 0.0).collect();
    let mut reflex: Vec<usize> = (0..n).filter(|&k| is_reflex[k]).collect();
    let mut alive = vec![true; n];
    let mut stale = 0usize;
    let mut left = n;
    let mut k = 0;
    // Corners tried since the last cut: a whole round with none is the
    // degenerate case.
    let mut tried = 0;
    while left > 3 {
        let (a, c) = (prev[k], next[k]);
        let is_ear = corner(&prev, &next, k) > 0.0 && {
            let (pa, pb, pc) = (xy(poly[a]), xy(poly[k]), xy(poly[c]));
            !reflex.iter().any(|&r| {
                if !is_reflex[r] || r == a || r == k || r == c {
                    return false;
                }
                let p = poly[r];
                if p == poly[a] || p == poly[k] || p == poly[c] {
                    return false;
                }
                let q = xy(p);
                (pb - pa).perp_dot(q - pa) > 0.0
                    && (pc - pb).perp_dot(q - pb) > 0.0
                    && (pa - pc).perp_dot(q - pc) > 0.0
            })
        };
        let proper = is_ear;
        let cut = if is_ear {
            Some(k)
        } else if tried >= left {
            // No proper ear in a whole round: the most convex corner.
            let mut best = (f64::NEG_INFINITY, k);
            let mut j = k;
            for _ in 0..left {
                let c = corner(&prev, &next, j);
                if c > best.0 {
                    best = (c, j);
                }
                j = next[j];
            }
            Some(best.1)
        } else {
            None
        };
        match cut {
            Some(e) => {
                let (a, c) = (prev[e], next[e]);
                out.push([poly[a], poly[e], poly[c]]);
                alive[e] = false;
                stale += usize::from(is_reflex[e]);
                is_reflex[e] = false;
                next[a] = c;
                prev[c] = a;
                left -= 1;
                tried = 0;
                if proper {
                    // Its neighbours may have turned convex (never the
                    // other way round).
                    for j in [a, c] {
                        if is_reflex[j] && corner(&prev, &next, j) > 0.0 {
                            is_reflex[j] = false;
                            stale += 1;
                        }
                    }
                } else {
                    // Past a forced cut the ring may fold: every corner
                    // is judged again.
                    for j in 0..n {
                        is_reflex[j] = alive[j] && corner(&prev, &next, j) <= 0.0;
                    }
                    reflex = (0..n).filter(|&j| is_reflex[j]).collect();
                    stale = 0;
                }
                // (Corners no longer reflex are dropped from the list once
                // they are half of it.)
                if 2 * stale > reflex.len() {
                    reflex.retain(|&j| is_reflex[j]);
                    stale = 0;
                }
                k = a;
            }
            None => {
                tried += 1;
                k = next[k];
            }
        }
    }
    let a = (0..n).find(|&i| alive[i]).unwrap_or(0);
    out.push([poly[a], poly[next[a]], poly[next[next[a]]]]);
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

    /// Concave outlines with many reflex corners (a star, a comb): every
    /// triangle counter-clockwise, n - 2 of them, covering the polygon's
    /// area exactly.
    #[test]
    fn ear_clipping_covers_concave_outlines() {
        let star: Vec<DVec3> = (0..400)
            .map(|k| {
                let a = k as f64 / 400.0 * std::f64::consts::TAU;
                let r = if k % 2 == 0 {
                    10.0
                } else {
                    4.0 + (k % 7) as f64 * 0.5
                };
                DVec3::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        let mut comb = vec![DVec3::new(0.0, 0.0, 0.0), DVec3::new(100.0, 0.0, 0.0)];
        for t in (0..50).rev() {
            // (Every gap's bottom at its own height: no three corners in
            // line once the teeth are cut.)
            let (x, y) = (2.0 * t as f64, 1.0 + 0.013 * t as f64);
            comb.extend([
                DVec3::new(x + 2.0, 10.0, 0.0),
                DVec3::new(x + 1.0, 10.0, 0.0),
                DVec3::new(x + 1.0, y, 0.0),
                DVec3::new(x, y, 0.0),
            ]);
        }
        for v in [star, comb] {
            let ring: Vec<u32> = (0..v.len() as u32).collect();
            let area = ring_area(&v, &ring);
            let mut out = Vec::new();
            ear_clip(&v, ring, &mut out);
            assert_eq!(out.len(), v.len() - 2);
            let mut sum = 0.0;
            for t in &out {
                let a = ring_area(&v, t.as_ref());
                assert!(a > 0.0, "a clockwise or flat triangle {t:?}");
                sum += a;
            }
            assert!((sum - area).abs() <= 1e-9 * area, "{sum} against {area}");
        }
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

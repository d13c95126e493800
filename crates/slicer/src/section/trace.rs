//! Marching a face's grid: exact crossings on the grid edges, linked cell
//! by cell into chains, then clipped to the real part of the face.

use super::trim::boundary_crossings;
use super::*;

impl<'m> Sectioner<'m> {
    /// Visits the exact crossings of `z = h` with every grid edge of every
    /// face, on the real part of the face, unordered, until `visit`
    /// returns false (cheap screening: no chaining, no refinement).
    /// Returns false when stopped early.
    pub fn for_each_crossing(&self, h: f64, visit: &mut dyn FnMut(&SectionPoint) -> bool) -> bool {
        let above = |z: f64| z >= h - self.z_eps;
        for (fi, g) in self.grids.iter().enumerate() {
            if g.range.1 < h - self.z_eps || g.range.0 > h + self.z_eps {
                continue;
            }
            let (nu, nv) = (g.us.len(), g.vs.len());
            let straddles = |r: Option<&(f64, f64)>| {
                r.is_some_and(|&(lo, hi)| hi >= h - self.z_eps && lo < h - self.z_eps)
            };
            let face = &self.model.faces[fi];
            let tol = self.on_boundary;
            let on_face = |p: &SectionPoint| {
                !g.trimmed || face.contains_uv(p.uv.x, p.uv.y) || self.near_boundary(fi, p.xyz, tol)
            };
            for j in 0..nv {
                let below_row = if j > 0 { g.row_range.get(j - 1) } else { None };
                if !(straddles(below_row) || straddles(g.row_range.get(j))) {
                    continue;
                }
                for i in 0..nu {
                    let here = above(g.z[j * nu + i]);
                    let mut edges = [None, None];
                    if i + 1 < nu && here != above(g.z[j * nu + i + 1]) {
                        edges[0] = Some(j * nu + i);
                    }
                    if j + 1 < nv && here != above(g.z[(j + 1) * nu + i]) {
                        edges[1] = Some(nu * nv + j * nu + i);
                    }
                    for e in edges.into_iter().flatten() {
                        let p = self.edge_crossing(fi, h, e);
                        if on_face(&p) && !visit(&p) {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }

    /// Crossings of `z = h` on the grid lines of face `fi`, linked into
    /// chains within the face (before trimming).
    pub(super) fn face_chains(&self, fi: usize, h: f64, out: &mut Vec<Vec<SectionPoint>>) {
        let g = &self.grids[fi];
        let s = &self.model.faces[fi].surface;
        let (nu, nv) = (g.us.len(), g.vs.len());
        let above = |z: f64| z >= h - self.z_eps;
        // Edge crossings, indexed: u-edges (i, j): (i,j)-(i+1,j) at j*nu+i,
        // v-edges (i, j): (i,j)-(i,j+1) at nu*nv + j*nu + i. `slot` maps an
        // edge to its crossing, `adj` holds each crossing's (at most two)
        // neighbours in the cells on either side of its edge.
        const NONE: u32 = u32::MAX;
        let mut slot = vec![NONE; 2 * nu * nv];
        let mut pts: Vec<SectionPoint> = Vec::new();
        let mut adj: Vec<[u32; 2]> = Vec::new();
        let mut crossing =
            |e: usize, pts: &mut Vec<SectionPoint>, adj: &mut Vec<[u32; 2]>| -> u32 {
                if slot[e] == NONE {
                    slot[e] = pts.len() as u32;
                    pts.push(self.edge_crossing(fi, h, e));
                    adj.push([NONE; 2]);
                }
                slot[e]
            };
        let mut pair =
            |a: usize, b: usize, pts: &mut Vec<SectionPoint>, adj: &mut Vec<[u32; 2]>| {
                let (ia, ib) = (crossing(a, pts, adj), crossing(b, pts, adj));
                for (x, y) in [(ia, ib), (ib, ia)] {
                    let n = &mut adj[x as usize];
                    if n[0] == NONE {
                        n[0] = y;
                    } else if n[1] == NONE {
                        n[1] = y;
                    }
                }
            };
        for j in 0..nv - 1 {
            let (lo, hi) = g.row_range[j];
            if hi < h - self.z_eps || lo >= h - self.z_eps {
                continue;
            }
            for i in 0..nu - 1 {
                let c00 = above(g.z[j * nu + i]);
                let c10 = above(g.z[j * nu + i + 1]);
                let c01 = above(g.z[(j + 1) * nu + i]);
                let c11 = above(g.z[(j + 1) * nu + i + 1]);
                let case = (c00 as u8) | (c10 as u8) << 1 | (c11 as u8) << 2 | (c01 as u8) << 3;
                if case == 0 || case == 15 {
                    continue;
                }
                let bottom = j * nu + i; // u-edge at j
                let top = (j + 1) * nu + i; // u-edge at j+1
                let left = nu * nv + j * nu + i; // v-edge at i
                let right = nu * nv + j * nu + i + 1; // v-edge at i+1
                match case {
                    1 | 14 => pair(left, bottom, &mut pts, &mut adj),
                    2 | 13 => pair(bottom, right, &mut pts, &mut adj),
                    3 | 12 => pair(left, right, &mut pts, &mut adj),
                    4 | 11 => pair(right, top, &mut pts, &mut adj),
                    6 | 9 => pair(bottom, top, &mut pts, &mut adj),
                    7 | 8 => pair(left, top, &mut pts, &mut adj),
                    5 | 10 => {
                        // Saddle: the cell centre decides.
                        let pc =
                            s.point(0.5 * (g.us[i] + g.us[i + 1]), 0.5 * (g.vs[j] + g.vs[j + 1]));
                        if (case == 5) == above(pc.z) {
                            pair(left, top, &mut pts, &mut adj);
                            pair(bottom, right, &mut pts, &mut adj);
                        } else {
                            pair(left, bottom, &mut pts, &mut adj);
                            pair(right, top, &mut pts, &mut adj);
                        }
                    }
                    _ => {}
                }
            }
        }
        // Walk the chains: open ones from their ends first, then loops.
        let n = pts.len();
        let mut used = vec![false; n];
        let mut chains = Vec::new();
        let degree = |k: usize| adj[k].iter().filter(|&&x| x != NONE).count();
        let starts = (0..n).filter(|&k| degree(k) == 1).chain(0..n);
        for start in starts.collect::<Vec<_>>() {
            if used[start] {
                continue;
            }
            let mut chain = vec![pts[start]];
            used[start] = true;
            let mut cur = start;
            while let Some(&next) = adj[cur].iter().find(|&&x| x != NONE && !used[x as usize]) {
                cur = next as usize;
                used[cur] = true;
                chain.push(pts[cur]);
            }
            if chain.len() > 2 && adj[cur].contains(&(start as u32)) {
                chain.push(pts[start]);
            }
            chains.push(chain);
        }
        if !g.trimmed {
            out.extend(chains);
            return;
        }
        let ends = boundary_crossings(&g.boundary, h, self.z_eps);
        let mut used = vec![false; ends.len()];
        let first = out.len();
        for chain in chains {
            self.clip_to_face(fi, h, chain, &ends, &mut used, out);
        }
        self.carry_over_sewing_gaps(fi, h, &ends, &mut used, &mut out[first..]);
        // Boundary crossings no chain reached: the section cuts a piece of
        // the face smaller than a grid cell (a corner). Pair them. A
        // crossing is reached when a piece passes through it, but where
        // two crossings coincide (the two sides of a seam: the seam edge
        // is in the loop twice) each piece reaching the point uses up one.
        let tol = self.options.join_tolerance;
        for (k, e) in ends.iter().enumerate() {
            if used[k] {
                continue;
            }
            let reaching = out[first..]
                .iter()
                .filter(|c| c.iter().any(|p| (p.xyz - *e).length() <= tol))
                .count();
            let twins_used = (0..ends.len())
                .filter(|&j| j != k && used[j] && (ends[j] - *e).length() <= tol)
                .count();
            used[k] = reaching > twins_used;
        }
        self.pair_loose_ends(fi, h, &ends, &mut used, out, first);
    }
}

//! Surface evaluation: point and all derivatives up to second order.
//!
//! `cargo bench -p trusurf-geometry --bench evaluate` prints the time per
//! batch of 1024 evaluations and the evaluations per second (one core).

use divan::{black_box, counter::ItemsCount, Bencher};
use trusurf_geometry::glam::DVec3;
use trusurf_geometry::{NurbsSurface, SurfaceSpec};

fn main() {
    divan::main();
}

const BATCH: usize = 1024;

/// A bicubic rational surface with an 8 x 8 control net, uneven knots and
/// weights between 0.5 and 1.5.
fn bicubic(rational: bool) -> NurbsSurface {
    let n = 8;
    let knots = vec![0.0, 0.0, 0.0, 0.0, 0.1, 0.3, 0.5, 0.8, 1.0, 1.0, 1.0, 1.0];
    let mut points = Vec::new();
    let mut weights = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 * 10.0, j as f64 * 10.0);
            points.push(DVec3::new(
                x,
                y,
                (0.3 * x).sin() * 5.0 + (0.2 * y).cos() * 3.0,
            ));
            weights.push(if rational {
                1.0 + 0.5 * ((i * 7 + j * 3) % 5) as f64 / 4.0 - 0.25
            } else {
                1.0
            });
        }
    }
    NurbsSurface::new(SurfaceSpec {
        degree: (3, 3),
        count: (n, n),
        knots: (knots.clone(), knots),
        points,
        weights,
        domain: None,
        periodic: [false, false],
    })
    .expect("valid surface")
}

fn params() -> Vec<(f64, f64)> {
    // A low-discrepancy walk over the domain.
    (0..BATCH)
        .map(|k| {
            let u = (k as f64 * 0.618_033_988_749_895).fract();
            let v = (k as f64 * 0.754_877_666_246_693).fract();
            (u, v)
        })
        .collect()
}

#[divan::bench(args = [true, false])]
fn derivs2_bicubic(bencher: Bencher, rational: bool) {
    let s = bicubic(rational);
    let uv = params();
    bencher.counter(ItemsCount::new(BATCH)).bench_local(|| {
        let mut acc = DVec3::ZERO;
        for &(u, v) in &uv {
            let d = s.derivs(black_box(u), black_box(v));
            acc += d.point + d.suu + d.svv + d.suv;
        }
        black_box(acc)
    });
}

#[divan::bench]
fn point_and_curvature_bicubic(bencher: Bencher) {
    let s = bicubic(true);
    let uv = params();
    bencher.counter(ItemsCount::new(BATCH)).bench_local(|| {
        let mut acc = 0.0;
        for &(u, v) in &uv {
            let d = s.derivs(black_box(u), black_box(v));
            if let Some(n) = d.natural_normal() {
                if let Some(c) = trusurf_geometry::steepest_ascent(n) {
                    acc += d.normal_curvature(n, c);
                }
            }
        }
        black_box(acc)
    });
}

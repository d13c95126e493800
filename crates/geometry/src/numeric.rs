//! Small one-dimensional searches and the relative tolerances shared by
//! the geometry and its users.

/// Relative size of a Newton step (against the point's distance from the
/// origin plus one, in mm) at which an iteration has converged.
pub const CONVERGED_STEP: f64 = 1e-13;

/// Relative distance (of a parameter range or of a position plus one mm)
/// within which two parameters or points are the same.
pub const SAME_POINT: f64 = 1e-12;

/// Fraction of the way to the middle of the domain that an evaluation on
/// a degenerate point (a pole) is moved to find the limit normal there.
pub const POLE_NUDGE: f64 = 1e-7;

/// Length of `s_u x s_v` against `|s_u|^2 + |s_v|^2` below which a
/// surface's normal is undefined (a pole, where one parameter direction
/// collapses): the direction of the cross product there is rounding noise.
pub const DEGENERATE_NORMAL: f64 = 1e-9;

/// `1 - |n_z|` below which a unit normal counts as vertical.
pub const VERTICAL_NORMAL: f64 = 1e-9;

/// Golden-section search for the maximum of `f` on `[a, b]`: `(t, f(t))`
/// after at most `iters` steps (or when the bracket stops shrinking).
pub fn golden_section_max(f: impl Fn(f64) -> f64, a: f64, b: f64, iters: usize) -> (f64, f64) {
    golden_section_max_within(f, a, b, iters, f64::NEG_INFINITY)
}

/// [`golden_section_max`] stopped as soon as the peak is known to
/// `value_tol`: once the best point evaluated and its neighbours in the
/// bracket (between which the peak of a unimodal `f` lies) are so close
/// that `f`, rising at most as steeply as it does between them, cannot
/// rise more than `value_tol` above the best point between them. (At a
/// smooth peak the slopes fall as the bracket shrinks, so this comes
/// well before the bracket's width does; at a kink they do not, and the
/// bracket must close in as far as the plain search's. The steps are
/// golden sections throughout, so a jump of `f` does not draw them as a
/// parabola's step would.) `(t, f(t))` of that best point; else as
/// [`golden_section_max`], but the best point evaluated where it is
/// higher than the bracket's middle.
pub fn golden_section_max_within(
    f: impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    iters: usize,
    value_tol: f64,
) -> (f64, f64) {
    golden_section_max_capped(f, a, b, iters, value_tol, None)
}

/// What a search for a maximum is looking for: values above `cutoff`
/// only, of a function that rises at most `lipschitz` per unit of its
/// argument (a distance from a set, along a segment that long).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ceiling {
    /// The steepest the function can rise or fall (per unit of its
    /// argument).
    pub lipschitz: f64,
    /// Values up to this one are not wanted.
    pub cutoff: f64,
}

impl Ceiling {
    /// The largest value `f` can take on `[a, b]`, from its value `fx` at
    /// a point `x` inside it, the highest evaluated there (infinite where
    /// it is not finite). (From the highest alone: a computed distance
    /// can have a notch, where a foot jumped to a nearer point, that a
    /// bound from a lower point would take for the function.)
    pub fn highest_on(&self, (a, b): (f64, f64), (x, fx): (f64, f64)) -> f64 {
        if fx.is_finite() {
            fx + self.lipschitz * (x - a).abs().max((b - x).abs())
        } else {
            f64::INFINITY
        }
    }
}

/// [`golden_section_max_within`], stopped too once nothing left in the
/// bracket can rise above `ceiling`'s cutoff (by its Lipschitz bound from
/// the highest point evaluated inside it): that point is then returned,
/// at most the cutoff, where the whole search's result, also a value in
/// the bracket, would be at most the cutoff too. Where the result is
/// above the cutoff, it is the whole search's.
pub fn golden_section_max_capped(
    f: impl Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    iters: usize,
    value_tol: f64,
    ceiling: Option<Ceiling>,
) -> (f64, f64) {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    // (The bracket's ends' values, once they are points evaluated.)
    let (mut fa, mut fb) = (f64::NAN, f64::NAN);
    for _ in 0..iters {
        let highest = if fc > fd { (c, fc) } else { (d, fd) };
        if ceiling.is_some_and(|ceiling| ceiling.highest_on((a, b), highest) <= ceiling.cutoff) {
            return highest;
        }
        if fc > fd {
            (b, fb) = (d, fd);
            (d, fd) = (c, fc);
            c = b - g * (b - a);
            fc = f(c);
        } else {
            (a, fa) = (c, fc);
            (c, fc) = (d, fd);
            d = a + g * (b - a);
            fd = f(d);
        }
        if (b - a).abs() <= f64::EPSILON * (a.abs() + b.abs()) {
            break;
        }
        // (No tolerance, no test: the plain search.)
        if value_tol == f64::NEG_INFINITY {
            continue;
        }
        let triple = if fc > fd {
            [(a, fa), (c, fc), (d, fd)]
        } else {
            [(c, fc), (d, fd), (b, fb)]
        };
        if steep_rise(triple).is_some_and(|rise| rise <= value_tol) {
            return triple[1];
        }
    }
    let t = 0.5 * (a + b);
    let last = (t, f(t));
    // (With a tolerance, the best point evaluated where it is higher than
    // the bracket's middle: on a function with a notch by the peak, the
    // middle can fall into it.)
    let best = if fc > fd { (c, fc) } else { (d, fd) };
    if value_tol > f64::NEG_INFINITY && best.1 > last.1 {
        best
    } else {
        last
    }
}

/// How far `f` can rise above the middle of three points `(x, f)` (in
/// increasing `x`, the middle the highest) between the outer two, at the
/// steeper of the slopes between them: that slope times their span.
/// `None` where a value is not finite or the middle is not the highest.
fn steep_rise([(x0, f0), (x1, f1), (x2, f2)]: [(f64, f64); 3]) -> Option<f64> {
    if !(f0.is_finite() && f1.is_finite() && f2.is_finite()) || f1 < f0 || f1 < f2 {
        return None;
    }
    let slope = ((f1 - f0) / (x1 - x0)).max((f1 - f2) / (x2 - x1));
    Some(slope * (x2 - x0))
}

/// Brent's search for the maximum of `f` on `[a, b]` from `x0` inside
/// it: parabolas through the best three points where they step well
/// inside the bracket, golden sections where they do not, until the
/// bracket around the best point is within `tol` (absolute, in `t`) or
/// after `iters` evaluations. `(t, f(t))` of the best point evaluated.
/// On a smooth peak it converges superlinearly (a few evaluations where
/// [`golden_section_max`] takes forty); on a kink or a plateau it is no
/// worse than golden sections. `f` may return `-inf` (no value there).
pub fn brent_max(
    f: impl Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    x0: f64,
    tol: f64,
    iters: usize,
) -> (f64, f64) {
    // (Minimises g = -f.)
    let golden = 0.5 * (3.0 - 5f64.sqrt());
    let x_start = if x0 > a && x0 < b {
        x0
    } else {
        a + golden * (b - a)
    };
    let (mut x, mut w, mut v) = (x_start, x_start, x_start);
    let gx0 = -f(x);
    let (mut gx, mut gw, mut gv) = (gx0, gx0, gx0);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    let tol = tol.max(f64::EPSILON * (a.abs() + b.abs()));
    for _ in 1..iters {
        let m = 0.5 * (a + b);
        let tol2 = 2.0 * tol;
        if (x - m).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let golden_step = |x: f64| if x >= m { a - x } else { b - x };
        let mut parabolic = false;
        if e.abs() > tol {
            let r = (x - w) * (gx - gv);
            let q = (x - v) * (gx - gw);
            let mut p = (x - v) * q - (x - w) * r;
            let mut q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let last = e;
            if p.is_finite()
                && q.is_finite()
                && p.abs() < (0.5 * q * last).abs()
                && p > q * (a - x)
                && p < q * (b - x)
            {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol.copysign(m - x);
                }
                parabolic = true;
            }
        }
        if !parabolic {
            e = golden_step(x);
            d = golden * e;
        }
        let u = if d.abs() >= tol {
            x + d
        } else {
            x + tol.copysign(d)
        };
        let gu = -f(u);
        if gu <= gx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, gv, w, gw, x, gx) = (w, gw, x, gx, u, gu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if gu <= gw || w == x {
                (v, gv, w, gw) = (w, gw, u, gu);
            } else if gu <= gv || v == x || v == w {
                (v, gv) = (u, gu);
            }
        }
    }
    (x, -gx)
}

/// The parameters of the local extremes of `f` near its sampled ones:
/// where a sample `values[k]` (of `f` at `ts[k]`) is above or below both
/// neighbours, the extreme by golden-section search between them
/// (`steps`), where it lies off the sample and beyond it.
pub fn extremes_between_samples(
    ts: &[f64],
    values: &[f64],
    f: impl Fn(f64) -> f64,
    steps: usize,
) -> Vec<f64> {
    let mut out = Vec::new();
    for k in 1..ts.len().min(values.len()).saturating_sub(1) {
        for sign in [1.0, -1.0] {
            let here = sign * values[k];
            if !(here > sign * values[k - 1] && here > sign * values[k + 1]) {
                continue;
            }
            let (t, v) = golden_section_max(|t| sign * f(t), ts[k - 1], ts[k + 1], steps);
            if t != ts[k] && v > here {
                out.push(t);
            }
        }
    }
    out
}

/// Golden-section steps that shrink a bracket by at least `ratio` (at
/// most `most`): each step keeps 0.618 of it.
pub fn golden_steps(ratio: f64, most: usize) -> usize {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    if !(ratio > 1.0) {
        return 1;
    }
    ((ratio.ln() / -g.ln()).ceil() as usize).clamp(1, most)
}

/// Golden-section search for the minimum of `f` on `[a, b]`.
pub fn golden_section_min(f: impl Fn(f64) -> f64, a: f64, b: f64, iters: usize) -> (f64, f64) {
    let (t, v) = golden_section_max(|x| -f(x), a, b, iters);
    (t, -v)
}

/// The parameter `t` in `[0, 1]` of the point of the segment `a`-`b`
/// nearest to `p` (0 for a segment of no length).
#[inline]
pub fn foot_on_segment(p: glam::DVec3, a: glam::DVec3, b: glam::DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Distance from `p` to the segment `a`-`b`.
#[inline]
pub fn dist_point_segment(p: glam::DVec3, a: glam::DVec3, b: glam::DVec3) -> f64 {
    (a.lerp(b, foot_on_segment(p, a, b)) - p).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A segment's distance from a point is that of its nearest point,
    /// sampled densely; a segment shrunk to a point is that point's.
    #[test]
    fn a_segment_s_distance_is_its_nearest_point_s() {
        use glam::DVec3;
        let (a, b) = (DVec3::new(1.0, 1.0, -1.0), DVec3::new(4.0, 5.0, 2.0));
        let n = 20000;
        for i in 0..50 {
            let f = i as f64;
            let q = DVec3::new((f * 0.37).sin(), (f * 0.71).cos(), (f * 0.13).sin()) * 6.0;
            let nearest = (0..=n)
                .map(|k| (a.lerp(b, k as f64 / n as f64) - q).length())
                .fold(f64::INFINITY, f64::min);
            let d = dist_point_segment(q, a, b);
            // (The samples lie (b - a) / n apart: the nearest one is at
            // most half that along the segment from the nearest point.)
            let step = (b - a).length() / n as f64;
            assert!(
                d <= nearest + 1e-12 && d >= nearest - 0.5 * step,
                "{q}: {d} {nearest}"
            );
        }
        let q = DVec3::new(2.0, 3.0, 1.0);
        assert_eq!(dist_point_segment(q, a, a), (q - a).length());
    }

    /// The rise bound is the steeper slope times the span, and none where
    /// the middle is not the highest.
    #[test]
    fn the_rise_between_three_points_is_the_steeper_slope_times_the_span() {
        let rise = steep_rise([(0.0, 1.0), (0.5, 2.0), (2.0, 1.5)]).unwrap();
        assert!((rise - 2.0 * 2.0).abs() < 1e-15, "{rise}");
        assert_eq!(steep_rise([(0.0, 1.0), (1.0, 0.5), (2.0, 0.0)]), None);
        assert_eq!(steep_rise([(0.0, 1.0), (1.0, 1.0), (2.0, 1.0)]), Some(0.0));
        assert_eq!(steep_rise([(0.0, f64::NAN), (1.0, 1.0), (2.0, 0.0)]), None);
    }

    /// A smooth function with one peak in [0, 1] (near 0.46), counting
    /// its evaluations in `calls`.
    fn counted_peak(calls: &std::cell::Cell<usize>) -> impl Fn(f64) -> f64 + Copy + '_ {
        move |t: f64| {
            calls.set(calls.get() + 1);
            (3.0 * t + 0.2).sin() + 0.1 * t * t * t
        }
    }

    /// Stopped at a value tolerance, the golden sections find a smooth
    /// peak to it in fewer evaluations than the forty of a bracket shrunk
    /// 1e8-fold, and a kink's peak as the plain search does.
    #[test]
    fn golden_sections_stop_once_the_peak_is_known_to_the_tolerance() {
        let calls = std::cell::Cell::new(0);
        let smooth = counted_peak(&calls);
        let (_, plain) = golden_section_max(smooth, 0.0, 1.0, 40);
        let plain_calls = calls.replace(0);
        for tol in [1e-6, 1e-9, 1e-12] {
            let (t, v) = golden_section_max_within(smooth, 0.0, 1.0, 40, tol);
            assert_eq!(v, smooth(t));
            assert!(
                v <= plain + 1e-15 && v >= plain - 2.0 * tol,
                "{tol}: {v} {plain}"
            );
            assert!(
                calls.replace(0) < plain_calls,
                "{tol}: no fewer evaluations"
            );
        }
        let kink = |t: f64| 1.0 - (t - 0.3).abs();
        let (t, v) = golden_section_max_within(kink, 0.0, 1.0, 60, 1e-9);
        assert!((t - 0.3).abs() < 1e-8 && (v - 1.0).abs() < 1e-8, "{t} {v}");
    }

    /// Run to its end with a tolerance, the search returns the best point
    /// it evaluated where the bracket's middle is lower: a notch just at
    /// the plain search's last point (a projection's foot jumping there)
    /// does not hide the peak it had found.
    #[test]
    fn a_notch_at_the_last_middle_does_not_hide_the_peak() {
        let kink = |t: f64| 1.0 - (t - 0.3).abs();
        let (t_plain, _) = golden_section_max(kink, 0.0, 1.0, 30);
        let highest = std::cell::Cell::new(f64::NEG_INFINITY);
        let notched = |t: f64| {
            let v = if t == t_plain { kink(t) - 1.0 } else { kink(t) };
            highest.set(highest.get().max(v));
            v
        };
        let (_, plain) = golden_section_max(notched, 0.0, 1.0, 30);
        assert!(
            plain < 0.5,
            "the notch is at the plain search's end: {plain}"
        );
        highest.set(f64::NEG_INFINITY);
        // (A kink never meets a zero tolerance: the search runs its steps.)
        let (t, v) = golden_section_max_within(notched, 0.0, 1.0, 30, 0.0);
        assert_eq!(v, highest.get(), "the best value evaluated");
        assert!((t - 0.3).abs() < 1e-6 && v > 1.0 - 1e-6, "{t} {v}");
    }

    /// Capped at a cutoff, the golden sections give the whole search's
    /// result wherever it is above the cutoff, a notch by the peak
    /// included; where it is not, a value at most the cutoff, in fewer
    /// evaluations the farther the peak lies below it.
    #[test]
    fn a_search_capped_below_its_peak_is_the_whole_search() {
        // Peaks of slope at most 1 on [0, 1] (1-Lipschitz): a kink at
        // `top` of height `h`, one notched where the first golden point
        // lies (0.618 on [0, 1]), and a smooth one.
        let kink = |top: f64, h: f64| move |t: f64| h - (t - top).abs();
        let notch = |f: &dyn Fn(f64) -> f64, t: f64| {
            if (t - 0.618).abs() < 0.01 {
                f(t) - 0.5
            } else {
                f(t)
            }
        };
        let calls = std::cell::Cell::new(0);
        let smooth = counted_peak(&calls);
        for top in [0.1, 0.3, 0.6, 0.9] {
            let plain = kink(top, 1.0);
            let notched = |t: f64| notch(&plain, t);
            let functions: [&dyn Fn(f64) -> f64; 3] = [&plain, &notched, &smooth];
            for f in functions {
                let whole = golden_section_max_within(f, 0.0, 1.0, 40, 1e-9);
                for cutoff in [-1.0, 0.0, whole.1 - 1e-3, whole.1 - 1e-7] {
                    let ceiling = Some(Ceiling {
                        lipschitz: 1.0,
                        cutoff,
                    });
                    let capped = golden_section_max_capped(f, 0.0, 1.0, 40, 1e-9, ceiling);
                    assert_eq!(capped, whole, "{top} {cutoff}");
                }
            }
        }
        // Below the cutoff: at most it, and sooner the lower the peak.
        calls.set(0);
        let (_, peak) = golden_section_max_within(smooth, 0.0, 1.0, 40, 0.0);
        let whole_calls = calls.get();
        let mut previous = whole_calls;
        for above in [1e-6, 1e-3, 0.1, 1.0] {
            let cutoff = peak + above;
            calls.set(0);
            let ceiling = Some(Ceiling {
                lipschitz: 3.3,
                cutoff,
            });
            let (t, v) = golden_section_max_capped(smooth, 0.0, 1.0, 40, 0.0, ceiling);
            assert!(v <= cutoff && v == smooth(t), "{cutoff}: {v}");
            assert!(calls.get() - 1 <= previous, "{cutoff}: {}", calls.get());
            previous = calls.get() - 1;
        }
        assert!(previous < whole_calls / 4, "{previous} of {whole_calls}");
    }

    /// Brent's search finds smooth peaks to its tolerance in a few
    /// evaluations, a kink's peak as golden sections do, a peak at the
    /// bracket's end, and skips points where `f` has no value.
    #[test]
    fn brent_finds_peaks_in_few_evaluations() {
        let calls = std::cell::Cell::new(0);
        let smooth = counted_peak(&calls);
        // The peak: 3 cos(3t + 0.2) + 0.3 t^2 = 0, by bisection here.
        let (mut lo, mut hi) = (0.3f64, 0.6f64);
        for _ in 0..100 {
            let m = 0.5 * (lo + hi);
            if 3.0 * (3.0 * m + 0.2).cos() + 0.3 * m * m > 0.0 {
                lo = m;
            } else {
                hi = m;
            }
        }
        let (t, v) = brent_max(smooth, 0.0, 1.0, 0.5, 1e-10, 100);
        assert!((t - lo).abs() <= 1e-8, "{t} vs {lo}");
        assert!((v - smooth(lo)).abs() <= 1e-15);
        assert!(calls.get() <= 20, "{} evaluations", calls.get());
        // A kink (no parabola fits): as good as golden sections.
        let kink = |t: f64| -(t - 0.3141).abs();
        let (t, v) = brent_max(kink, 0.0, 1.0, 0.9, 1e-10, 200);
        assert!((t - 0.3141).abs() <= 1e-8 && v <= 0.0, "{t}");
        // Rising to the bracket's end.
        let (t, _) = brent_max(|t| t, 0.0, 1.0, 0.5, 1e-10, 200);
        assert!(t >= 1.0 - 1e-8, "{t}");
        // No value on the left half: the peak on the right is found.
        let holed = |t: f64| {
            if t < 0.5 {
                f64::NEG_INFINITY
            } else {
                -(t - 0.7) * (t - 0.7)
            }
        };
        let (t, v) = brent_max(holed, 0.0, 1.0, 0.2, 1e-10, 200);
        assert!((t - 0.7).abs() <= 1e-6 && v.is_finite(), "{t} {v}");
    }

    /// The top and bottom of a sine between its samples, where they are
    /// beyond the samples; none where the samples rise throughout.
    #[test]
    fn extremes_hidden_between_samples_are_found() {
        let f = |t: f64| (t + 0.3).sin();
        let ts: Vec<f64> = (0..=12).map(|k| k as f64 * 0.5).collect();
        let vs: Vec<f64> = ts.iter().map(|&t| f(t)).collect();
        let found = extremes_between_samples(&ts, &vs, f, 60);
        let want = [
            std::f64::consts::FRAC_PI_2 - 0.3,
            1.5 * std::f64::consts::PI - 0.3,
        ];
        assert_eq!(found.len(), 2, "{found:?}");
        for (t, w) in found.iter().zip(want) {
            assert!((t - w).abs() < 1e-6, "{t} against {w}");
        }
        let rising: Vec<f64> = ts.iter().map(|&t| t * t).collect();
        assert!(extremes_between_samples(&ts, &rising, |t| t * t, 60).is_empty());
    }

    #[test]
    fn finds_the_extremes_of_a_parabola() {
        let (t, v) = golden_section_max(|x| 3.0 - (x - 0.3).powi(2), -1.0, 2.0, 100);
        assert!((t - 0.3).abs() < 1e-7 && (v - 3.0).abs() < 1e-14);
        let (t, v) = golden_section_min(|x| (x + 0.7).powi(2) + 1.0, -2.0, 1.0, 100);
        assert!((t + 0.7).abs() < 1e-7 && (v - 1.0).abs() < 1e-14);
    }

    #[test]
    fn golden_steps_shrink_the_bracket_enough() {
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for ratio in [1.5, 10.0, 1e3, 1e8] {
            let n = golden_steps(ratio, 200);
            assert!(g.powi(n as i32) * ratio <= 1.0, "{ratio}: {n}");
            assert!(
                g.powi(n as i32 - 1) * ratio > 1.0,
                "{ratio}: {n} is more than needed"
            );
        }
        assert_eq!(golden_steps(1e30, 60), 60);
        assert_eq!(golden_steps(0.5, 60), 1);
        assert_eq!(golden_steps(f64::NAN, 60), 1);
    }
}

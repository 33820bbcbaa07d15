//! What the figures share: axis ranges that survive NaN, empty and constant data, the
//! histogram's bins, and the colour scales (sequential for errors, diverging for
//! correlations, categorical for balls).

use plotters::style::RGBColor;

/// Equal-width bins over `[lo, lo + width · counts.len()]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Bins {
    /// Lower edge of the first bin.
    pub lo: f64,
    /// Width of every bin (> 0).
    pub width: f64,
    /// How many values fall in each bin: `[lo + k·width, lo + (k+1)·width)`, the last
    /// bin closed (it holds the maximum).
    pub counts: Vec<usize>,
}

impl Bins {
    /// Upper edge of the last bin.
    pub fn hi(&self) -> f64 {
        self.lo + self.width * self.counts.len() as f64
    }
}

/// The finite values of `v` (a NaN error would poison every range and count).
pub fn finite(v: &[f64]) -> Vec<f64> {
    v.iter().copied().filter(|x| x.is_finite()).collect()
}

/// The bin count of a histogram of `n` values: √n, kept between 5 and 40.
pub fn bin_count(n: usize) -> usize {
    ((n as f64).sqrt().ceil() as usize).clamp(5, 40)
}

/// `k` bins over the finite values of `values`, from 0 (position errors are ≥ 0; a
/// negative value moves the start down) to their maximum; None without finite values.
/// Non-finite values are left out (the caption counts the values shown).
pub fn histogram_bins(values: &[f64], k: usize) -> Option<Bins> {
    let v = finite(values);
    if v.is_empty() || k == 0 {
        return None;
    }
    let (lo, hi) = span(&v)?;
    let lo = lo.min(0.0);
    let width = if hi > lo { (hi - lo) / k as f64 } else { 1e-3 };
    let mut counts = vec![0usize; k];
    for x in v {
        let i = ((x - lo) / width).floor();
        // The maximum lands on the last bin's upper edge: it belongs to the last bin.
        let i = if i < 0.0 { 0 } else { (i as usize).min(k - 1) };
        counts[i] += 1;
    }
    Some(Bins { lo, width, counts })
}

/// (min, max) of the finite values; None without any.
pub fn span(v: &[f64]) -> Option<(f64, f64)> {
    v.iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(None, |acc, x| match acc {
            None => Some((x, x)),
            Some((a, b)) => Some((a.min(x), b.max(x))),
        })
}

/// An axis range around `[lo, hi]` with `pad` (a fraction of the span) on each side;
/// a constant or empty range gets a span of its own so that the axis can be drawn.
pub fn padded(range: Option<(f64, f64)>, pad: f64) -> (f64, f64) {
    match range {
        None => (0.0, 1.0),
        Some((lo, hi)) => {
            let span = hi - lo;
            if span > 0.0 && span.is_finite() {
                (lo - pad * span, hi + pad * span)
            } else {
                let half = (lo.abs() * 0.05).max(0.5);
                (lo - half, hi + half)
            }
        }
    }
}

/// Widen `(x, y)` ranges so that one mm is as long on both axes of a `w × h` pixel plot
/// (a top view keeps the workspace's shape).
pub fn equal_aspect(x: (f64, f64), y: (f64, f64), w: f64, h: f64) -> ((f64, f64), (f64, f64)) {
    let (sx, sy) = (x.1 - x.0, y.1 - y.0);
    if !(sx > 0.0 && sy > 0.0 && w > 0.0 && h > 0.0) {
        return (x, y);
    }
    let per_px = (sx / w).max(sy / h);
    let grow = |r: (f64, f64), px: f64| {
        let c = 0.5 * (r.0 + r.1);
        let half = 0.5 * per_px * px;
        (c - half, c + half)
    };
    (grow(x, w), grow(y, h))
}

/// A tick label of `v` on an axis spanning `span`: as many decimals as the span needs
/// (two significant digits of a step), scientific notation below 1e-4.
pub fn tick(v: f64, span: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if !(span.is_finite() && span > 0.0) {
        return format!("{v}");
    }
    if span < 1e-4 {
        return format!("{v:.1e}");
    }
    let decimals = (1.0 - (span / 5.0).log10().floor()).clamp(0.0, 6.0) as usize;
    let t = format!("{v:.decimals$}");
    // "-0.000" reads as a sign error.
    if t.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        return format!("{:.decimals$}", 0.0);
    }
    t
}

fn lerp(a: (u8, u8, u8), b: (u8, u8, u8), t: f64) -> RGBColor {
    let m = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * t).round() as u8;
    RGBColor(m(a.0, b.0), m(a.1, b.1), m(a.2, b.2))
}

/// Colour of `t` in [0, 1] on a perceptually ordered scale (viridis, five stops):
/// dark blue for small errors, yellow for large ones; readable printed in grey too.
pub fn sequential(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    lerp(STOPS[i], STOPS[i + 1], x - i as f64)
}

/// Colour of a correlation ρ in [−1, 1]: blue (−1), white (0), red (+1).
pub fn diverging(rho: f64) -> RGBColor {
    let r = if rho.is_finite() {
        rho.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let white = (255, 255, 255);
    if r < 0.0 {
        lerp(white, (33, 102, 172), -r)
    } else {
        lerp(white, (178, 24, 43), r)
    }
}

/// Distinct colours for categories (balls), cycling after ten.
pub fn categorical(i: usize) -> RGBColor {
    const C: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let c = C[i % C.len()];
    RGBColor(c.0, c.1, c.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Count by comparing against every bin's edges (not by the index formula).
    fn count_by_edges(v: &[f64], b: &Bins) -> Vec<usize> {
        let k = b.counts.len();
        (0..k)
            .map(|i| {
                let (a, z) = (b.lo + i as f64 * b.width, b.lo + (i + 1) as f64 * b.width);
                v.iter()
                    .filter(|&&x| x >= a && (x < z || (i == k - 1 && x <= z + 1e-12)))
                    .count()
            })
            .collect()
    }

    #[test]
    fn bins_hold_every_finite_value_once() {
        let v: Vec<f64> = (0..997)
            .map(|i| ((i * 7919) % 1000) as f64 / 137.0)
            .collect();
        let b = histogram_bins(&v, 23).unwrap();
        assert_eq!(b.counts.iter().sum::<usize>(), 997);
        assert_eq!(b.counts, count_by_edges(&v, &b));
        assert!((b.hi() - 999.0 / 137.0).abs() < 1e-9);
    }

    #[test]
    fn bins_of_known_values() {
        // 0.5, 1.5, …, 9.5 and the maximum 10 on 10 bins of width 1 from 0.
        let mut v: Vec<f64> = (0..10).map(|i| i as f64 + 0.5).collect();
        v.push(10.0);
        let b = histogram_bins(&v, 10).unwrap();
        assert_eq!((b.lo, b.width), (0.0, 1.0));
        assert_eq!(b.counts, [1, 1, 1, 1, 1, 1, 1, 1, 1, 2]);
    }

    #[test]
    fn nan_empty_and_constant_data_give_drawable_ranges() {
        assert!(histogram_bins(&[], 10).is_none());
        assert!(histogram_bins(&[f64::NAN, f64::INFINITY], 10).is_none());
        let b = histogram_bins(&[f64::NAN, 2.0, 2.0], 5).unwrap();
        assert_eq!(b.counts.iter().sum::<usize>(), 2);
        let b = histogram_bins(&[0.0, 0.0], 5).unwrap();
        assert!(b.width > 0.0 && b.counts[0] == 2);
        let (lo, hi) = padded(span(&[3.0, 3.0]), 0.05);
        assert!(lo < 3.0 && hi > 3.0);
        assert_eq!(padded(None, 0.1), (0.0, 1.0));
    }

    #[test]
    fn equal_aspect_gives_both_axes_the_same_mm_per_pixel() {
        let (x, y) = equal_aspect((0.0, 100.0), (0.0, 10.0), 400.0, 300.0);
        let (px, py) = ((x.1 - x.0) / 400.0, (y.1 - y.0) / 300.0);
        assert!((px - py).abs() < 1e-12 && (px - 0.25).abs() < 1e-12);
        assert!((0.5 * (y.0 + y.1) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn ticks_have_the_decimals_their_axis_needs() {
        assert_eq!(tick(-1.5, 2.0), "-1.50");
        assert_eq!(tick(1500.0, 2000.0), "1500");
        assert_eq!(tick(0.005, 0.012), "0.0050");
        assert_eq!(tick(-0.0, 1.0), "0.00");
        assert_eq!(tick(2e-6, 5e-6), "2.0e-6");
        assert_eq!(tick(f64::NAN, 1.0), "");
    }

    #[test]
    fn colour_scales_end_where_they_say() {
        assert_eq!(sequential(0.0), RGBColor(68, 1, 84));
        assert_eq!(sequential(1.0), RGBColor(253, 231, 37));
        assert_eq!(sequential(f64::NAN), sequential(0.0));
        assert_eq!(diverging(0.0), RGBColor(255, 255, 255));
        assert_eq!(diverging(1.0), RGBColor(178, 24, 43));
        assert_eq!(diverging(-1.0), RGBColor(33, 102, 172));
        assert_eq!(categorical(10), categorical(0));
    }
}

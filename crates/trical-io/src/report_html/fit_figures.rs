//! The figures of an identification: residuals per ball and per measurement, the
//! parameters' corrections beside their σ's, the correlation heat map, and the predicted
//! accuracy beside the achieved one.

use plotters::coord::Shift;
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::error_figures::{Drawn, FONT, err, svg};
use super::scales;
use crate::report::{GroupResiduals, MeasurementResidual, ParameterLine, PredictedAccuracy};

/// The label of a residual group.
pub fn group_label(ball: Option<u32>) -> String {
    ball.map_or_else(|| "points".to_string(), |b| format!("ball {b}"))
}

/// Residuals per ball (RMS and max bars) beside the residual of every measurement
/// (coloured by its ball). `None` without any group.
pub fn residuals(groups: &[GroupResiduals], each: &[MeasurementResidual]) -> Option<Drawn> {
    if groups.is_empty() {
        return None;
    }
    Some(svg((960, 380), |root| {
        let (left, right) = root.split_horizontally(360);
        per_group(&left, groups)?;
        per_measurement(&right, groups, each)
    }))
}

/// Category labels with `names[0]` on the top row (plotters counts rows upward).
fn top_down(names: &[String]) -> impl Fn(&SegmentValue<usize>) -> String + '_ {
    let m = names.len();
    category(move |i| {
        names
            .get(m.saturating_sub(i + 1))
            .cloned()
            .unwrap_or_default()
    })
}

/// A chart's legend, upper right, on a light box (the series' `.label`s).
fn legend<'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, CT>,
    font_size: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, font_size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()
        .map_err(err)
}

/// `n` ≥ 1 categories 0..n−1 on an axis (plotters counts an integer range's end as a
/// category of its own).
fn categories(
    n: usize,
) -> plotters::coord::ranged1d::SegmentedCoord<plotters::coord::types::RangedCoordusize> {
    (0..n.max(1) - 1).into_segmented()
}

fn category<T: Fn(usize) -> String>(label: T) -> impl Fn(&SegmentValue<usize>) -> String {
    move |v| match v {
        SegmentValue::CenterOf(i) => label(*i),
        _ => String::new(),
    }
}

fn per_group(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    g: &[GroupResiduals],
) -> Result<(), String> {
    let top = g
        .iter()
        .map(|x| x.max)
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.12;
    let labels: Vec<String> = g.iter().map(|x| group_label(x.ball)).collect();
    let mut chart = ChartBuilder::on(area)
        .caption("per ball", (FONT, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(62)
        .build_cartesian_2d(categories(g.len()), 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(g.len())
        .x_label_formatter(&category(|i| labels.get(i).cloned().unwrap_or_default()))
        .y_desc("residual (mm)")
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    let bar = |i: usize, v: f64, c: RGBColor, m: (u32, u32)| {
        let v = if v.is_finite() { v } else { 0.0 };
        let mut r = Rectangle::new(
            [
                (SegmentValue::Exact(i), 0.0),
                (SegmentValue::Exact(i + 1), v),
            ],
            c.filled(),
        );
        r.set_margin(0, 0, m.0, m.1);
        r
    };
    let (max_c, rms_c) = (RGBColor(158, 202, 225), RGBColor(33, 113, 181));
    chart
        .draw_series(
            g.iter()
                .enumerate()
                .map(|(i, x)| bar(i, x.max, max_c, (6, 6))),
        )
        .map_err(err)?
        .label("max")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], max_c.filled()));
    chart
        .draw_series(
            g.iter()
                .enumerate()
                .map(|(i, x)| bar(i, x.rms, rms_c, (14, 14))),
        )
        .map_err(err)?
        .label("rms")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], rms_c.filled()));
    legend(&mut chart, 14)
}

fn per_measurement(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    groups: &[GroupResiduals],
    each: &[MeasurementResidual],
) -> Result<(), String> {
    let mut chart = ChartBuilder::on(area)
        .caption("per measurement (pose)", (FONT, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(62)
        .build_cartesian_2d(
            0.0..(each.len().max(1) as f64 + 1.0),
            0.0..each
                .iter()
                .map(|r| r.mm)
                .filter(|x| x.is_finite())
                .fold(0.0, f64::max)
                .max(1e-6)
                * 1.12,
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("measurement")
        .y_desc("residual (mm)")
        .x_labels(8)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    if each.is_empty() {
        chart
            .plotting_area()
            .draw(&Text::new(
                "not in this report",
                (0.3, 0.0),
                (FONT, 16).into_font(),
            ))
            .map_err(err)?;
        return Ok(());
    }
    for (gi, g) in groups.iter().enumerate() {
        let c = scales::categorical(gi);
        chart
            .draw_series(
                each.iter()
                    .enumerate()
                    .filter(|(_, r)| r.ball == g.ball && r.mm.is_finite())
                    .map(|(k, r)| Circle::new(((k + 1) as f64, r.mm), 3, c.filled())),
            )
            .map_err(err)?
            .label(group_label(g.ball))
            .legend(move |(x, y)| Circle::new((x + 5, y), 4, c.filled()));
    }
    legend(&mut chart, 13)
}

/// The parameters of one unit: their corrections (identified − nominal) beside their
/// σ's, one bar each, the names on the shared rows.
pub fn parameters(lines: &[&ParameterLine], unit: &str) -> Option<Drawn> {
    if lines.is_empty() {
        return None;
    }
    let h = 90 + 22 * lines.len() as u32;
    Some(svg((960, h), |root| {
        let (left, right) = root.split_horizontally(560);
        let change: Vec<f64> = lines.iter().map(|l| l.identified - l.nominal).collect();
        let std: Vec<f64> = lines.iter().map(|l| l.std).collect();
        let names: Vec<String> = lines.iter().map(|l| l.name.clone()).collect();
        bars(
            &left,
            &names,
            &change,
            &format!("correction, identified − nominal ({unit})"),
            RGBColor(49, 130, 189),
            true,
        )?;
        bars(
            &right,
            &names,
            &std,
            &format!("σ ({unit})"),
            RGBColor(230, 85, 13),
            false,
        )
    }))
}

/// Horizontal bars of `v` on rows named `names` (the names drawn when `label_rows`).
fn bars(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    names: &[String],
    v: &[f64],
    title: &str,
    colour: RGBColor,
    label_rows: bool,
) -> Result<(), String> {
    let finite = scales::finite(v);
    let lo = finite.iter().copied().fold(0.0, f64::min);
    let hi = finite.iter().copied().fold(0.0, f64::max);
    let (lo, hi) = scales::padded(Some((lo, hi)), 0.08);
    let m = names.len();
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(if label_rows { 96 } else { 8 })
        .build_cartesian_2d(lo..hi, categories(m))
        .map_err(err)?;
    let row_name = top_down(names);
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(m)
        .y_label_formatter(&row_name)
        .x_labels(5)
        .x_label_formatter(&|x| scales::tick(*x, hi - lo))
        .label_style((FONT, 13))
        .draw()
        .map_err(err)?;
    // The first parameter on the top row.
    chart
        .draw_series(v.iter().enumerate().map(|(k, &x)| {
            let row = m - 1 - k;
            let x = if x.is_finite() { x } else { 0.0 };
            let mut r = Rectangle::new(
                [
                    (0.0, SegmentValue::Exact(row)),
                    (x, SegmentValue::Exact(row + 1)),
                ],
                colour.filled(),
            );
            r.set_margin(3, 3, 0, 0);
            r
        }))
        .map_err(err)?;
    Ok(())
}

/// The correlation heat map of `names` (`rho`: one row per parameter), with its scale.
pub fn correlations(names: &[String], rho: &[Vec<f64>]) -> Option<Drawn> {
    let m = names.len();
    if m == 0 || rho.len() != m || rho.iter().any(|r| r.len() != m) {
        return None;
    }
    let cell = (560 / m as u32).clamp(12, 40);
    let side = cell * m as u32;
    Some(svg((side + 260, side + 150), |root| {
        let (map, bar) = root.split_horizontally(side + 170);
        let mut chart = ChartBuilder::on(&map)
            .margin(10)
            .x_label_area_size(100)
            .y_label_area_size(100)
            .build_cartesian_2d(categories(m), categories(m))
            .map_err(err)?;
        let row = top_down(names);
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(m)
            .y_labels(m)
            .x_label_formatter(&|_| String::new())
            .y_label_formatter(&row)
            .y_label_style((FONT, 12))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(
                (0..m)
                    .flat_map(|a| (0..m).map(move |b| (a, b)))
                    .map(|(a, b)| {
                        // Row a of the matrix on the a-th row from the top.
                        let y = m - 1 - a;
                        Rectangle::new(
                            [
                                (SegmentValue::Exact(b), SegmentValue::Exact(y)),
                                (SegmentValue::Exact(b + 1), SegmentValue::Exact(y + 1)),
                            ],
                            scales::diverging(rho[a][b]).filled(),
                        )
                    }),
            )
            .map_err(err)?;
        // Column names read downwards from under their column (plotters centres rotated
        // axis labels on the tick, half of them under the map).
        let below = (FONT, 12)
            .into_font()
            .transform(FontTransform::Rotate90)
            .into_text_style(&map)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (i, name) in names.iter().enumerate() {
            let (x, y) = chart.backend_coord(&(SegmentValue::CenterOf(i), SegmentValue::Exact(0)));
            map.draw(&Text::new(name.clone(), (x, y + 6), below.clone()))
                .map_err(err)?;
        }
        rho_bar(&bar)
    }))
}

fn rho_bar(area: &DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String> {
    let mut chart = ChartBuilder::on(area)
        .caption("ρ", (FONT, 16))
        .margin_top(18)
        .margin_bottom(110)
        .margin_right(10)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..1.0, -1.0..1.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(5)
        .y_label_formatter(&|v| format!("{v:+.1}"))
        .label_style((FONT, 13))
        .draw()
        .map_err(err)?;
    let steps = 40;
    chart
        .draw_series((0..steps).map(|k| {
            let (a, b) = (
                -1.0 + 2.0 * k as f64 / steps as f64,
                -1.0 + 2.0 * (k + 1) as f64 / steps as f64,
            );
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                scales::diverging(0.5 * (a + b)).filled(),
            )
        }))
        .map_err(err)?;
    Ok(())
}

/// One bar of the accuracy figure: label, value, band (5–95 %), colour.
type AccuracyBar = (String, f64, Option<(f64, f64)>, RGBColor);

/// Predicted (bar at the median, whiskers over the 5–95 % band) beside the achieved
/// mean and largest error, when `achieved` (mean, max) is known.
pub fn accuracy(p: &PredictedAccuracy, achieved: Option<(f64, f64)>) -> Drawn {
    let mut rows: Vec<AccuracyBar> = vec![
        (
            "mean, predicted".into(),
            p.mean_mm,
            Some((p.band.mean_lo, p.band.mean_hi)),
            RGBColor(158, 202, 225),
        ),
        (
            "max, predicted".into(),
            p.max_mm,
            Some((p.band.max_lo, p.band.max_hi)),
            RGBColor(158, 202, 225),
        ),
    ];
    if let Some((mean, max)) = achieved {
        rows.insert(
            1,
            ("mean, achieved".into(), mean, None, RGBColor(33, 113, 181)),
        );
        rows.push(("max, achieved".into(), max, None, RGBColor(33, 113, 181)));
    }
    let top = rows
        .iter()
        .flat_map(|(_, v, b, _)| [Some(*v), b.map(|b| b.1)])
        .flatten()
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.12;
    let n = rows.len();
    svg((640, 340), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption("calibrated accuracy (mm)", (FONT, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(categories(n), 0.0..top)
            .map_err(err)?;
        let label = category(|i| rows.get(i).map(|r| r.0.clone()).unwrap_or_default());
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&label)
            .y_desc("position error (mm)")
            .y_labels(6)
            .y_label_formatter(&|v| format!("{v:.3}"))
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(err)?;
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        chart
            .draw_series(rows.iter().enumerate().map(|(i, (_, v, _, c))| {
                let mut r = Rectangle::new(
                    [
                        (SegmentValue::Exact(i), 0.0),
                        (SegmentValue::Exact(i + 1), finite(*v)),
                    ],
                    c.filled(),
                );
                r.set_margin(0, 0, 18, 18);
                r
            }))
            .map_err(err)?;
        chart
            .draw_series(rows.iter().enumerate().filter_map(|(i, (_, _, b, _))| {
                let (lo, hi) = (*b)?;
                Some(PathElement::new(
                    vec![
                        (SegmentValue::CenterOf(i), finite(lo)),
                        (SegmentValue::CenterOf(i), finite(hi)),
                    ],
                    BLACK.stroke_width(2),
                ))
            }))
            .map_err(err)?;
        Ok(())
    })
}

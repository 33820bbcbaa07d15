//! The figures of the validation errors: a histogram per model (each on its own scale,
//! the thesis' Fig. 5.4) and the error versus position in the workspace (top and side
//! views, each point coloured by its error).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::scales::{self, Bins};

/// The font of every figure's text (the browser lays it out; see the workspace
/// Cargo.toml on why plotters has no font of its own).
pub(crate) const FONT: &str = "sans-serif";

/// One drawn figure: its SVG (no XML namespace URL: it is inline in HTML) and the pixel
/// width it was drawn at (the page caps its width there).
#[derive(Debug, Clone)]
pub struct Figure {
    /// The `<svg>` element.
    pub svg: String,
    /// Its natural width, px.
    pub width: u32,
}

/// Why a figure could not be drawn (plotters' message; the page says it in its place).
pub type Drawn = Result<Figure, String>;

/// Draw into a `size` SVG with `draw`, and clean it for inlining.
pub(crate) fn svg(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> Drawn {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    // Inline SVG in HTML needs no namespace; dropping it leaves the page without any URL.
    let svg = buf.replacen(r#" xmlns="http://www.w3.org/2000/svg""#, "", 1);
    Ok(Figure { svg, width: size.0 })
}

/// Map a plotters error to the page's message.
pub(crate) fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A histogram of one model's errors (mm) on its own scale; `None` without finite
/// errors (the page says there are none).
pub fn histogram(errors_mm: &[f64], title: &str, colour: RGBColor) -> Option<Drawn> {
    let n = scales::finite(errors_mm).len();
    let bins = scales::histogram_bins(errors_mm, scales::bin_count(n))?;
    Some(svg((560, 340), |root| {
        draw_histogram(root, &bins, title, colour)
    }))
}

fn draw_histogram(
    root: &DrawingArea<SVGBackend<'_>, Shift>,
    b: &Bins,
    title: &str,
    colour: RGBColor,
) -> Result<(), String> {
    let top = b.counts.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.08;
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(56)
        .build_cartesian_2d(b.lo..b.hi(), 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc("position error (mm)")
        .y_desc("points")
        .x_labels(6)
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(b.counts.iter().enumerate().map(|(k, &c)| {
            let x0 = b.lo + k as f64 * b.width;
            let mut r = Rectangle::new(
                [(x0, 0.0), (x0 + b.width, c as f64)],
                colour.mix(0.85).filled(),
            );
            r.set_margin(0, 0, 1, 1);
            r
        }))
        .map_err(err)?;
    Ok(())
}

/// The error of each point at its position: top view (x, y) and side view (x, z), one
/// colour scale from 0 to the largest error, with its colour bar. `None` without
/// positions or finite errors.
pub fn workspace(positions_mm: &[[f64; 3]], errors_mm: &[f64], title: &str) -> Option<Drawn> {
    let pts: Vec<([f64; 3], f64)> = positions_mm
        .iter()
        .zip(errors_mm)
        .filter(|(p, e)| e.is_finite() && p.iter().all(|c| c.is_finite()))
        .map(|(p, e)| (*p, *e))
        .collect();
    if pts.is_empty() {
        return None;
    }
    let e_max = pts.iter().map(|(_, e)| *e).fold(0.0, f64::max).max(1e-9);
    Some(svg((960, 420), |root| {
        let root = root.titled(title, (FONT, 20)).map_err(err)?;
        let (views, bar) = root.split_horizontally(860);
        let (top, side) = views.split_horizontally(430);
        view(&top, &pts, e_max, (0, 1), "top view", ("x (mm)", "y (mm)"))?;
        view(
            &side,
            &pts,
            e_max,
            (0, 2),
            "side view",
            ("x (mm)", "z (mm)"),
        )?;
        colour_bar(&bar, e_max)
    }))
}

/// One view: the points' coordinates `axes` (indices into xyz), equal mm per pixel.
fn view(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    pts: &[([f64; 3], f64)],
    e_max: f64,
    axes: (usize, usize),
    caption: &str,
    desc: (&str, &str),
) -> Result<(), String> {
    let xs: Vec<f64> = pts.iter().map(|(p, _)| p[axes.0]).collect();
    let ys: Vec<f64> = pts.iter().map(|(p, _)| p[axes.1]).collect();
    let x = scales::padded(scales::span(&xs), 0.06);
    let y = scales::padded(scales::span(&ys), 0.06);
    // The plot area is the view less the label areas and margins below.
    let (w, h) = area.dim_in_pixel();
    let (x, y) = scales::equal_aspect(
        x,
        y,
        f64::from(w).max(1.0) - 82.0,
        f64::from(h).max(1.0) - 80.0,
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 16))
        .margin(8)
        .x_label_area_size(44)
        .y_label_area_size(62)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(desc.0)
        .y_desc(desc.1)
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    // Largest errors last, drawn over the small ones.
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.sort_by(|&a, &b| pts[a].1.total_cmp(&pts[b].1));
    chart
        .draw_series(order.into_iter().map(|i| {
            let (p, e) = pts[i];
            Circle::new(
                (p[axes.0], p[axes.1]),
                4,
                scales::sequential(e / e_max).filled(),
            )
        }))
        .map_err(err)?;
    Ok(())
}

/// The colour bar: the scale from 0 to `e_max` mm.
fn colour_bar(area: &DrawingArea<SVGBackend<'_>, Shift>, e_max: f64) -> Result<(), String> {
    let mut chart = ChartBuilder::on(area)
        .caption("mm", (FONT, 15))
        .margin_top(40)
        .margin_bottom(52)
        .margin_right(8)
        .y_label_area_size(52)
        .build_cartesian_2d(0.0..1.0, 0.0..e_max)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .label_style((FONT, 13))
        .draw()
        .map_err(err)?;
    let steps = 64;
    chart
        .draw_series((0..steps).map(|k| {
            let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
            Rectangle::new(
                [(0.0, a * e_max), (1.0, b * e_max)],
                scales::sequential(0.5 * (a + b)).filled(),
            )
        }))
        .map_err(err)?;
    Ok(())
}

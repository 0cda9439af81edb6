//! Draws a [`Chart`] with plotters, into an SVG string or PNG bytes.
//!
//! Text in PNGs is rasterised by `ab_glyph` from DejaVu Sans compiled into the binary
//! (`assets/fonts/`), registered once as the `sans-serif` family: no system font lookup, so
//! a machine without fontconfig or any font draws the same pixels. SVGs name `sans-serif`
//! and leave the glyphs to the viewer (the embedded font only measures text for layout).
//! Both outputs are deterministic: the same chart gives the same bytes.

use super::PlotError;
use super::chart::{BarChart, Chart, LineChart, LinePoint, Rgb, XScale};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;
use std::sync::Once;

/// Image width, pixels.
pub const WIDTH: u32 = 960;
/// Image height, pixels.
pub const HEIGHT: u32 = 600;

const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";
const TITLE_PX: f64 = 26.0;
const AXIS_PX: f64 = 20.0;
const TICK_PX: f64 = 16.0;
const LEGEND_PX: f64 = 17.0;
const GRID: RGBColor = RGBColor(225, 225, 225);
const INK: RGBColor = RGBColor(30, 30, 30);

/// How a chart is drawn: a size factor for print (every length and font grows with it; 2
/// gives a 1920 × 1200 PNG) and whether the title is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    /// Size factor, 0.5 to 8.
    pub scale: f64,
    /// Whether to draw the title (`--no-title` leaves it to the caption).
    pub title: bool,
}

impl Default for Look {
    fn default() -> Look {
        Look {
            scale: 1.0,
            title: true,
        }
    }
}

impl Look {
    fn width(&self) -> u32 {
        self.u(WIDTH)
    }
    fn height(&self) -> u32 {
        self.u(HEIGHT)
    }
    fn px(&self, v: f64) -> f64 {
        v * self.scale
    }
    fn u(&self, v: u32) -> u32 {
        (f64::from(v) * self.scale).round().max(1.0) as u32
    }
    fn i(&self, v: i32) -> i32 {
        (f64::from(v) * self.scale).round() as i32
    }
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font (a unit test renders with it).
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// The chart as an SVG document.
pub(super) fn svg(chart: &Chart, look: &Look) -> Result<String, PlotError> {
    register_font();
    let mut out = String::new();
    {
        let root =
            SVGBackend::with_string(&mut out, (look.width(), look.height())).into_drawing_area();
        draw(&root, chart, look)?;
        root.present().map_err(draw_err)?;
    }
    Ok(out)
}

/// The chart as a PNG file (8-bit RGB).
pub(super) fn png(chart: &Chart, look: &Look) -> Result<Vec<u8>, PlotError> {
    register_font();
    let (w, h) = (look.width(), look.height());
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw(&root, chart, look)?;
        root.present().map_err(draw_err)?;
    }
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .map_err(|e| PlotError::Encode(e.to_string()))?;
    writer
        .write_image_data(&pixels)
        .map_err(|e| PlotError::Encode(e.to_string()))?;
    writer
        .finish()
        .map_err(|e| PlotError::Encode(e.to_string()))?;
    Ok(out)
}

/// A legend entry: colour, label, and the line's style index (`None`: a bar's swatch).
type Entry<'a> = (Rgb, &'a str, Option<usize>);

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
    look: &Look,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let (title, entries): (&str, Vec<Entry>) = match chart {
        Chart::Line(c) => (
            &c.title,
            c.series
                .iter()
                .filter_map(|s| s.label.as_deref().map(|l| (s.colour, l, Some(s.style))))
                .collect(),
        ),
        Chart::Bar(c) => (
            &c.title,
            c.series
                .iter()
                .filter_map(|s| s.label.as_deref().map(|l| (s.colour, l, None)))
                .collect(),
        ),
    };
    let body = if look.title {
        draw_title(root, title, look)?
    } else {
        root.split_vertically(look.i(8)).1
    };
    let plot_area = if entries.is_empty() {
        body
    } else {
        let style: TextStyle = (FAMILY, look.px(LEGEND_PX)).into_font().into();
        let mut widest = 0;
        for (_, label, _) in &entries {
            widest = widest.max(body.estimate_text_size(label, &style).map_err(draw_err)?.0);
        }
        let width = (widest + look.u(64)).min(look.width() * 2 / 5);
        let (plot_area, legend) = body.split_horizontally(look.width() - width);
        draw_legend(&legend, &entries, look)?;
        plot_area
    };
    match chart {
        Chart::Line(c) => draw_lines(&plot_area, c, look),
        Chart::Bar(c) => draw_bars(&plot_area, c, look),
    }
}

/// Splits a title that does not fit on one line at the `, ` or ` (` nearest its middle.
fn split_title(title: &str) -> Option<(&str, &str)> {
    let mid = title.len() / 2;
    title
        .match_indices(", ")
        .chain(title.match_indices(" ("))
        .min_by_key(|(i, _)| i.abs_diff(mid))
        .map(|(i, sep)| {
            let cut = if sep == ", " { i + 1 } else { i };
            (title[..cut].trim_end(), title[cut..].trim_start())
        })
}

/// Draws the title centred at the top, shrunk or on two lines if it is too wide, and returns
/// the area below it.
fn draw_title<'a, DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &'a str,
    look: &Look,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    let room = look.width() - look.u(24);
    let width = |t: &str, px: f64| -> Result<u32, PlotError> {
        let style: TextStyle = (FAMILY, px).into_font().into();
        Ok(root.estimate_text_size(t, &style).map_err(draw_err)?.0)
    };
    let mut lines: Vec<&'a str> = vec![title];
    let mut px = look.px(TITLE_PX);
    while width(title, px)? > room && px > look.px(19.0) {
        px -= look.px(2.0);
    }
    if width(title, px)? > room {
        if let Some((a, b)) = split_title(title) {
            lines = vec![a, b];
            px = look.px(TITLE_PX - 4.0);
            while lines.iter().any(|l| width(l, px).is_ok_and(|w| w > room)) && px > look.px(14.0) {
                px -= look.px(2.0);
            }
        }
    }
    let style = (FAMILY, px)
        .into_font()
        .color(&INK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    let line_px = (px * 1.25) as i32;
    for (i, l) in lines.iter().enumerate() {
        root.draw(&Text::new(
            l.to_string(),
            ((look.width() / 2) as i32, look.i(10) + line_px * i as i32),
            style.clone(),
        ))
        .map_err(draw_err)?;
    }
    let used = look.i(10) + line_px * lines.len() as i32 + look.i(8);
    Ok(root.split_vertically(used).1)
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    look: &Look,
) -> Result<(), PlotError> {
    let style = (FAMILY, look.px(LEGEND_PX))
        .into_font()
        .color(&INK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let step = look.px(LEGEND_PX * 1.6) as i32;
    for (i, (colour, label, line)) in entries.iter().enumerate() {
        let y = look.i(24) + step * i as i32;
        let c = rgb(*colour);
        match line {
            Some(k) => {
                let (x0, x1) = (look.i(2), look.i(36));
                dashed(
                    area,
                    &[(x0, y), (x1, y)],
                    *k,
                    c.stroke_width(look.u(3)),
                    look,
                )?;
                marker(area, (look.i(19), y), *k, look.i(5), c.filled())?;
            }
            None => {
                area.draw(&Rectangle::new(
                    [(look.i(8), y - look.i(8)), (look.i(30), y + look.i(8))],
                    c.filled(),
                ))
                .map_err(draw_err)?;
            }
        }
        area.draw(&Text::new(
            label.to_string(),
            (look.i(42), y),
            style.clone(),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}

/// Dash and gap lengths of the line styles, pixels at scale 1: solid, long dashes, short
/// dashes. A line's style index picks one (index modulo 3) and a marker (index modulo 5), so
/// fifteen series look different even where their lines coincide.
const DASHES: [Option<(f64, f64)>; 3] = [None, Some((14.0, 7.0)), Some((4.0, 5.0))];

/// Draws the polyline `pts` (pixels of `area`) in style `k`: solid or dashed.
fn dashed<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    pts: &[(i32, i32)],
    k: usize,
    style: ShapeStyle,
    look: &Look,
) -> Result<(), PlotError> {
    let pts: Vec<(f64, f64)> = pts
        .iter()
        .map(|&(x, y)| (f64::from(x), f64::from(y)))
        .collect();
    for seg in dash_segments(&pts, DASHES[k % DASHES.len()], look.scale) {
        let seg: Vec<(i32, i32)> = seg
            .iter()
            .map(|&(x, y)| (x.round() as i32, y.round() as i32))
            .collect();
        area.draw(&PathElement::new(seg, style)).map_err(draw_err)?;
    }
    Ok(())
}

/// The pieces of a polyline that are drawn under a dash pattern of `(on, off)` lengths at
/// scale 1 (`None`: the whole line).
fn dash_segments(pts: &[(f64, f64)], dash: Option<(f64, f64)>, scale: f64) -> Vec<Vec<(f64, f64)>> {
    let Some((on, off)) = dash else {
        return vec![pts.to_vec()];
    };
    let (on, off) = (on * scale, off * scale);
    let mut out = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    let (mut drawing, mut left) = (true, on);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        if drawing && current.is_empty() {
            current.push(a);
        }
        let mut at = 0.0;
        while len - at > left {
            at += left;
            let t = at / len;
            let p = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            current.push(p);
            if drawing {
                out.push(std::mem::take(&mut current));
            } else {
                current = vec![p];
            }
            drawing = !drawing;
            left = if drawing { on } else { off };
        }
        left -= len - at;
        if drawing {
            current.push(b);
        } else {
            current.clear();
        }
    }
    if drawing && current.len() >= 2 {
        out.push(current);
    }
    out
}

/// Draws a marker of style `k` (circle, triangle, square, diamond, cross) centred at `at`
/// (pixels of `area`), `r` pixels in radius.
fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    k: usize,
    r: i32,
    style: ShapeStyle,
) -> Result<(), PlotError> {
    let (x, y) = at;
    let shift = |pts: &[(i32, i32)]| -> Vec<(i32, i32)> {
        pts.iter().map(|(dx, dy)| (x + dx, y + dy)).collect()
    };
    match k % 5 {
        0 => area.draw(&Circle::new(at, r, style)),
        1 => area.draw(&Polygon::new(
            shift(&[(0, -r - 1), (r + 1, r), (-r - 1, r)]),
            style,
        )),
        2 => area.draw(&Rectangle::new([(x - r, y - r), (x + r, y + r)], style)),
        3 => area.draw(&Polygon::new(
            shift(&[(0, -r - 2), (r + 2, 0), (0, r + 2), (-r - 2, 0)]),
            style,
        )),
        _ => area
            .draw(&PathElement::new(
                shift(&[(-r, -r), (r, r)]),
                style.stroke_width(3),
            ))
            .and_then(|_| {
                area.draw(&PathElement::new(
                    shift(&[(-r, r), (r, -r)]),
                    style.stroke_width(3),
                ))
            }),
    }
    .map_err(draw_err)
}

/// Decimals for tick labels over a span (so neighbouring ticks read differently).
fn decimals(span: f64) -> usize {
    if !span.is_finite() || span >= 20.0 {
        0
    } else if span >= 2.0 {
        1
    } else if span >= 0.2 {
        2
    } else {
        3
    }
}

/// A number as a tick label: `decimals` places, without a trailing `.0…` or `-0`.
fn tick(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// Tick label on a logarithmic axis (values from 1-2-5 decades).
fn log_tick(v: f64) -> String {
    if v >= 1.0 { tick(v, 0) } else { tick(v, 3) }
}

/// The range of the values with a margin; a single value gets a range around it.
fn padded(lo: f64, hi: f64, pad: f64) -> Range<f64> {
    if !lo.is_finite() || !hi.is_finite() {
        return 0.0..1.0;
    }
    let (a, b) = if hi - lo < 1e-12 {
        let d = if lo.abs() > 1e-9 { lo.abs() * 0.1 } else { 1.0 };
        (lo - d, hi + d)
    } else {
        let m = (hi - lo) * pad;
        (lo - m, hi + m)
    };
    // Values that are never negative get no negative axis.
    if lo >= 0.0 && a < 0.0 { 0.0..b } else { a..b }
}

fn finite(p: &LinePoint) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

fn draw_lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &LineChart,
    look: &Look,
) -> Result<(), PlotError> {
    let points = c
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| finite(p));
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in points {
        let b = p.band.filter(|b| b.is_finite()).unwrap_or(0.0);
        x_lo = x_lo.min(p.x);
        x_hi = x_hi.max(p.x);
        y_lo = y_lo.min(c.y_range.clamp(p.y - b));
        y_hi = y_hi.max(c.y_range.clamp(p.y + b));
    }
    let y = padded(y_lo, y_hi, 0.06);
    let yd = decimals(y.end - y.start);
    let y_fmt = move |v: &f64| tick(*v, yd);
    let log = c.x_scale == XScale::Log && x_lo > 0.0 && x_hi > x_lo;
    let x = if log {
        x_lo / 1.1..x_hi * 1.1
    } else {
        padded(x_lo, x_hi, 0.03)
    };
    let xd = decimals(x.end - x.start);
    let x_fmt = move |v: &f64| if log { log_tick(*v) } else { tick(*v, xd) };
    match (log, &c.log_ticks) {
        (true, Some(t)) => {
            let x = x.log_scale().with_key_points(t.clone());
            line_panel(area, c, x, y, &x_fmt, &y_fmt, look)
        }
        (true, None) => line_panel(area, c, x.log_scale(), y, &x_fmt, &y_fmt, look),
        (false, _) => line_panel(area, c, x, y, &x_fmt, &y_fmt, look),
    }
}

fn line_panel<DB, X>(
    area: &DrawingArea<DB, Shift>,
    c: &LineChart,
    x: X,
    y: Range<f64>,
    x_fmt: &dyn Fn(&f64) -> String,
    y_fmt: &dyn Fn(&f64) -> String,
    look: &Look,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin(look.u(16))
        .x_label_area_size(look.u(64))
        .y_label_area_size(look.u(84))
        .build_cartesian_2d(x, y)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc(c.x_label.as_str())
        .y_desc(c.y_label.as_str())
        .axis_desc_style((FAMILY, look.px(AXIS_PX)).into_font().color(&INK))
        .label_style((FAMILY, look.px(TICK_PX)).into_font().color(&INK))
        .bold_line_style(GRID)
        .light_line_style(WHITE)
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(x_fmt)
        .y_label_formatter(y_fmt)
        .draw()
        .map_err(draw_err)?;
    // Markers of coinciding points are dodged sideways, a few pixels per series, so that
    // identical series still show every policy's marker.
    let marked: Vec<usize> = (0..c.series.len())
        .filter(|&i| c.series[i].markers)
        .collect();
    let dodge = |i: usize| -> i32 {
        let rank = marked.iter().position(|&m| m == i).unwrap_or(0) as f64;
        let mid = (marked.len().max(1) - 1) as f64 / 2.0;
        (f64::from(look.i(11)) * (rank - mid)).round() as i32
    };
    for (index, s) in c.series.iter().enumerate() {
        let colour = rgb(s.colour);
        // Bands: one polygon per run of consecutive points that have one.
        let mut run: Vec<&LinePoint> = Vec::new();
        let flush = |run: &mut Vec<&LinePoint>| -> Vec<(f64, f64)> {
            let cut = |v: f64| c.y_range.clamp(v);
            let mut poly: Vec<(f64, f64)> = run.iter().map(|p| (p.x, cut(p.y + band(p)))).collect();
            poly.extend(run.iter().rev().map(|p| (p.x, cut(p.y - band(p)))));
            run.clear();
            poly
        };
        let mut polygons = Vec::new();
        for p in s.points.iter().filter(|p| finite(p)) {
            if band(p) > 0.0 {
                run.push(p);
            } else if !run.is_empty() {
                polygons.push(flush(&mut run));
            }
        }
        if !run.is_empty() {
            polygons.push(flush(&mut run));
        }
        chart
            .draw_series(
                polygons
                    .into_iter()
                    .map(|poly| Polygon::new(poly, colour.mix(0.2 * s.opacity).filled())),
            )
            .map_err(draw_err)?;
        // Lines and markers in pixels, so that dashes keep their length on any axis.
        let pixels = chart.plotting_area().strip_coord_spec();
        let (bx, by) = pixels.get_base_pixel();
        let at: Vec<(i32, i32)> = s
            .points
            .iter()
            .filter(|p| finite(p))
            .map(|p| {
                let (x, y) = chart.backend_coord(&(p.x, p.y));
                (x - bx, y - by)
            })
            .collect();
        let style = colour.mix(s.opacity).stroke_width(look.u(s.width));
        // Thin context lines (raw curves behind a moving mean) stay solid.
        let k = if s.width >= 2 { s.style } else { 0 };
        dashed(&pixels, &at, k, style, look)?;
        if s.markers {
            let dx = dodge(index);
            for &(x, y) in &at {
                marker(
                    &pixels,
                    (x + dx, y),
                    s.style,
                    look.i(5),
                    colour.mix(s.opacity).filled(),
                )?;
            }
        }
    }
    Ok(())
}

fn band(p: &LinePoint) -> f64 {
    p.band.filter(|b| b.is_finite() && *b > 0.0).unwrap_or(0.0)
}

fn draw_bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &BarChart,
    look: &Look,
) -> Result<(), PlotError> {
    let n = c.groups.len().max(1);
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for s in &c.series {
        for b in s.values.iter().flatten() {
            if b.value.is_finite() {
                let e = b.ci.filter(|e| e.is_finite()).unwrap_or(0.0);
                lo = lo.min(c.y_range.clamp(b.value - e));
                hi = hi.max(c.y_range.clamp(b.value + e));
            }
        }
    }
    if hi - lo < 1e-12 {
        hi = lo + 1.0;
    }
    let span = hi - lo;
    let y = if lo < 0.0 { lo - 0.08 * span } else { 0.0 }..hi + 0.08 * span;
    let yd = decimals(y.end - y.start);
    let y_fmt = move |v: &f64| tick(*v, yd);
    let groups = c.groups.clone();
    let x_fmt = move |v: &f64| {
        let i = v.round();
        if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < groups.len() {
            groups[i as usize].clone()
        } else {
            String::new()
        }
    };
    let mut chart = ChartBuilder::on(area)
        .margin(look.u(16))
        .x_label_area_size(look.u(64))
        .y_label_area_size(look.u(84))
        .build_cartesian_2d(-0.5..n as f64 - 0.5, y)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc(c.x_label.as_str())
        .y_desc(c.y_label.as_str())
        .axis_desc_style((FAMILY, look.px(AXIS_PX)).into_font().color(&INK))
        .label_style((FAMILY, look.px(TICK_PX)).into_font().color(&INK))
        .bold_line_style(GRID)
        .light_line_style(WHITE)
        .x_labels(n)
        .y_labels(8)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .draw()
        .map_err(draw_err)?;
    for g in 0..c.groups.len() {
        let present: Vec<_> = c
            .series
            .iter()
            .filter_map(|s| {
                s.values
                    .get(g)
                    .copied()
                    .flatten()
                    .filter(|b| b.value.is_finite())
                    .map(|b| (s.colour, b))
            })
            .collect();
        let k = present.len().max(1) as f64;
        let slot = (0.8 / k).min(0.5);
        let start = g as f64 - slot * k / 2.0;
        for (j, (colour, b)) in present.iter().enumerate() {
            let x0 = start + slot * j as f64 + slot * 0.05;
            let x1 = start + slot * (j + 1) as f64 - slot * 0.05;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, 0.0), (x1, b.value)],
                    rgb(*colour).filled(),
                )))
                .map_err(draw_err)?;
            if let Some(e) = b.ci.filter(|e| e.is_finite() && *e > 0.0) {
                let xm = (x0 + x1) / 2.0;
                let cap = (x1 - x0) * 0.25;
                let style = INK.stroke_width(look.u(2));
                let (low, high) = (c.y_range.clamp(b.value - e), c.y_range.clamp(b.value + e));
                chart
                    .draw_series([
                        PathElement::new(vec![(xm, low), (xm, high)], style),
                        PathElement::new(vec![(xm - cap, high), (xm + cap, high)], style),
                        PathElement::new(vec![(xm - cap, low), (xm + cap, low)], style),
                    ])
                    .map_err(draw_err)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::chart::{Bar, BarSeries, LineSeries};

    fn line() -> Chart {
        Chart::Line(LineChart {
            title: "t".into(),
            x_label: "fleet size [drones]".into(),
            y_label: "delivery success [%]".into(),
            x_scale: XScale::Log,
            log_ticks: Some(vec![5.0, 50.0, 200.0]),
            series: vec![LineSeries {
                label: Some("safegpt".into()),
                colour: Rgb(0, 114, 178),
                width: 3,
                opacity: 1.0,
                markers: true,
                style: 1,
                points: [(5.0, 90.0), (50.0, 95.0), (200.0, 99.0)]
                    .iter()
                    .map(|&(x, y)| LinePoint {
                        x,
                        y,
                        band: Some(2.0),
                    })
                    .collect(),
            }],
            y_range: crate::plot::chart::ValueRange::PERCENT,
        })
    }

    #[test]
    fn dashes_split_a_line_and_solid_keeps_it_whole() {
        let line = [(0.0, 0.0), (100.0, 0.0)];
        assert_eq!(dash_segments(&line, None, 1.0), vec![line.to_vec()]);
        let long = dash_segments(&line, DASHES[1], 1.0);
        // 14 on, 7 off over 100 px: 5 dashes.
        assert_eq!(long.len(), 5, "{long:?}");
        assert!(long.iter().all(|d| d.len() >= 2));
        let drawn: f64 = long.iter().map(|d| d[d.len() - 1].0 - d[0].0).sum();
        assert!((drawn - 70.0).abs() < 1e-9, "{drawn}");
        // Twice the scale, twice the dash.
        assert_eq!(dash_segments(&line, DASHES[1], 2.0).len(), 3);
    }

    #[test]
    fn each_policy_has_its_own_marker_and_dash() {
        use crate::plot::chart::policy_style;
        let names = safegpt_policies::registry::names();
        let styles: Vec<(usize, usize)> = names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let k = policy_style(n, i);
                (k % 5, k % DASHES.len())
            })
            .collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert_ne!(a, b, "two policies look alike: {styles:?}");
            }
        }
        // The style shows in the drawing: a dashed series is many path pieces.
        let mut c = line();
        let one = svg(&c, &Look::default())
            .unwrap()
            .matches("<polyline")
            .count();
        if let Chart::Line(l) = &mut c {
            l.series[0].style = 0;
        }
        let solid = svg(&c, &Look::default())
            .unwrap()
            .matches("<polyline")
            .count();
        assert!(one > solid, "{one} pieces dashed, {solid} solid");
    }

    #[test]
    fn ticks_read_cleanly() {
        assert_eq!(tick(10.0, 1), "10");
        assert_eq!(tick(2.50, 2), "2.5");
        assert_eq!(tick(-0.0001, 2), "0");
        assert_eq!(log_tick(20.000000001), "20");
        assert_eq!(decimals(100.0), 0);
        assert_eq!(decimals(0.5), 2);
    }

    #[test]
    fn the_same_chart_gives_the_same_bytes() {
        let c = line();
        let a = svg(&c, &Look::default()).unwrap();
        assert_eq!(a, svg(&c, &Look::default()).unwrap());
        assert!(a.contains("fleet size [drones]"), "{a}");
        assert!(a.contains("<polygon") || a.contains("<path"), "{a}");
        let p = png(&c, &Look::default()).unwrap();
        assert_eq!(p, png(&c, &Look::default()).unwrap());
        assert_eq!(&p[1..4], b"PNG");
    }

    #[test]
    fn bars_render_with_and_without_a_legend() {
        let bars = |label: Option<&str>| {
            Chart::Bar(BarChart {
                title: "bars".into(),
                x_label: "drone".into(),
                y_label: "battery [%]".into(),
                groups: vec!["1".into(), "2".into()],
                series: vec![BarSeries {
                    label: label.map(String::from),
                    colour: Rgb(1, 2, 3),
                    values: vec![
                        Some(Bar {
                            value: 40.0,
                            ci: Some(1.0),
                        }),
                        None,
                    ],
                }],
                y_range: crate::plot::chart::ValueRange::NON_NEGATIVE,
            })
        };
        for c in [bars(Some("a")), bars(None)] {
            assert!(svg(&c, &Look::default()).unwrap().contains("battery [%]"));
            assert!(png(&c, &Look::default()).unwrap().len() > 1000);
        }
    }

    /// A count near 0 with a wide interval: its band and error bar stop at 0, and the axis
    /// shows no negative tick; left unbounded, both reach below 0 (so the test can fail).
    #[test]
    fn bands_and_error_bars_of_counts_stop_at_zero() {
        use crate::plot::chart::ValueRange;
        let negative_tick = |svg: &str| svg.lines().any(|l| l.starts_with('-'));
        let count_line = |range: ValueRange| {
            let Chart::Line(mut l) = line() else {
                unreachable!()
            };
            for p in &mut l.series[0].points {
                p.y = 0.4;
                p.band = Some(3.0);
            }
            l.y_range = range;
            Chart::Line(l)
        };
        let count_bars = |range: ValueRange| {
            Chart::Bar(BarChart {
                title: "lost".into(),
                x_label: "policy".into(),
                y_label: "drones lost [per episode]".into(),
                groups: vec!["a".into()],
                series: vec![BarSeries {
                    label: None,
                    colour: Rgb(1, 2, 3),
                    values: vec![Some(Bar {
                        value: 0.2,
                        ci: Some(1.5),
                    })],
                }],
                y_range: range,
            })
        };
        for chart in [count_line, count_bars] {
            let bounded = svg(&chart(ValueRange::NON_NEGATIVE), &Look::default()).unwrap();
            let free = svg(&chart(ValueRange::ANY), &Look::default()).unwrap();
            assert!(!negative_tick(&bounded), "{bounded}");
            assert!(negative_tick(&free), "{free}");
        }
        assert_eq!(ValueRange::PERCENT.clamp(103.0), 100.0);
        assert_eq!(
            crate::plot::chart::metric_range("lost_drones").clamp(-1.0),
            0.0
        );
        assert_eq!(
            crate::plot::chart::metric_range("episode_return").clamp(-1.0),
            -1.0
        );
    }
}

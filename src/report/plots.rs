//! Report figures for kedopt.
//!
//! Every figure is built by a *pure* function from plain data and returned as a
//! [`Figure`] holding both an SVG document and a PNG image (encoded in memory).
//! Nothing here touches the file system; the caller decides where to write.
//!
//! Degenerate input (empty series, NaN/inf values, a single point, a constant
//! field, zero ranges) never panics: non-finite values are skipped, zero ranges
//! are padded and empty plots show a "no data" note. Only structurally invalid
//! input (e.g. a heatmap whose `values` do not match `xs.len() * ys.len()`, or a
//! zero image size) is reported as a [`PlotError`].
//!
//! Text in PNGs is rasterised with the embedded DejaVu Sans font (registered
//! once with plotters' `ab_glyph` font backend); SVGs carry `<text>` elements
//! with `font-family="sans-serif"`.

use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

mod heatmap;
mod line;
mod mode_shape;
mod pareto;
mod raster_fix;
#[cfg(test)]
mod tests;

pub use heatmap::{heatmap, heatmap_grid, Heatmap, Polar};
pub use line::{line_plot, LinePlot, Series, SeriesKind};
pub use mode_shape::{mode_shape_grid, mode_shape_plot, ModeShape};
pub use pareto::{pareto_plot, Pareto};

/// A rendered figure: the same drawing as an SVG document and as a PNG image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Figure {
    /// Standalone SVG document (UTF-8).
    pub svg: String,
    /// PNG file contents (8-bit RGB).
    pub png: Vec<u8>,
}

/// A labelled point drawn on top of a plot (worst pose, reference design, ...).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    /// Text drawn next to the marker (and used in legends). May be empty.
    pub label: String,
}

impl Marker {
    pub fn new(x: f64, y: f64, label: impl Into<String>) -> Self {
        Self {
            x,
            y,
            label: label.into(),
        }
    }
}

/// Errors from building a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Requested image size is zero or absurdly large.
    #[error("invalid figure size {width}x{height} px")]
    InvalidSize { width: u32, height: u32 },
    /// Heatmap values do not match the grid.
    #[error(
        "heatmap '{title}': {values} values given for a grid of {columns} columns x {rows} rows"
    )]
    ShapeMismatch {
        title: String,
        values: usize,
        columns: usize,
        rows: usize,
    },
    /// The embedded font could not be registered with plotters.
    #[error("font error: {0}")]
    Font(String),
    /// The plotting backend failed while drawing.
    #[error("drawing failed: {0}")]
    Drawing(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Drawing(e.to_string())
    }
}

/// Result alias of this module.
pub type Result<T, E = PlotError> = std::result::Result<T, E>;

// ---------------------------------------------------------------------------
// Font
// ---------------------------------------------------------------------------

static FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));

/// Font family name under which the embedded font is registered.
pub(crate) const FONT: &str = "sans-serif";

pub(crate) const TITLE_PX: f64 = 22.0;
pub(crate) const LABEL_PX: f64 = 17.0;
pub(crate) const TICK_PX: f64 = 14.0;
pub(crate) const LEGEND_PX: f64 = 14.0;

/// Registers the embedded DejaVu Sans with plotters exactly once.
pub(crate) fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            for style in [FontStyle::Normal, FontStyle::Bold] {
                plotters::style::register_font(FONT, style, FONT_BYTES)
                    .map_err(|_| "embedded DejaVuSans.ttf is not a valid font".to_string())?;
            }
            Ok(())
        })
        .clone()
        .map_err(PlotError::Font)
}

/// The embedded font, parsed once (for the PNG text renderer).
pub(crate) fn font_ref() -> Result<ab_glyph::FontRef<'static>> {
    static FONT_REF: OnceLock<Option<ab_glyph::FontRef<'static>>> = OnceLock::new();
    FONT_REF
        .get_or_init(|| ab_glyph::FontRef::try_from_slice(FONT_BYTES).ok())
        .clone()
        .ok_or_else(|| PlotError::Font("embedded DejaVuSans.ttf is not a valid font".into()))
}

pub(crate) fn text(px: f64) -> TextStyle<'static> {
    (FONT, px).into_font().color(&BLACK)
}

// ---------------------------------------------------------------------------
// Rendering to SVG + PNG
// ---------------------------------------------------------------------------

/// Something that can draw itself onto any plotters backend.
pub(crate) trait Paint {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>;
}

const MAX_SIDE: u32 = 16_384;

/// Draws `p` twice (SVG and bitmap) on a white background and encodes the PNG; the two
/// drawings are independent and run side by side (on the pool's threads: a report's figures
/// cost about half the wall time they did one after the other).
pub(crate) fn render<P: Paint + Sync>(width: u32, height: u32, p: &P) -> Result<Figure> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(PlotError::InvalidSize { width, height });
    }
    ensure_font()?;
    let (svg, png) = rayon::join(|| svg_of(width, height, p), || png_of(width, height, p));
    Ok(Figure {
        svg: svg?,
        png: png?,
    })
}

fn svg_of<P: Paint>(width: u32, height: u32, p: &P) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        p.paint(&root)?;
        root.present()?;
    }
    Ok(svg)
}

fn png_of<P: Paint>(width: u32, height: u32, p: &P) -> Result<Vec<u8>> {
    let mut buf = vec![255u8; width as usize * height as usize * 3];
    {
        let backend = BitMapBackend::with_buffer(&mut buf, (width, height));
        let root = raster_fix::RasterFix::new(backend, font_ref()?).into_drawing_area();
        root.fill(&WHITE)?;
        p.paint(&root)?;
        root.present()?;
    }
    let mut png = Vec::new();
    {
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&buf, width, height, image::ColorType::Rgb8)
            .map_err(|e| PlotError::Encode(e.to_string()))?;
    }
    Ok(png)
}

// ---------------------------------------------------------------------------
// Colours
// ---------------------------------------------------------------------------

/// Viridis (matplotlib) sampled at t = 0, 0.1, ..., 1.
const VIRIDIS: [(u8, u8, u8); 11] = [
    (0x44, 0x01, 0x54),
    (0x48, 0x24, 0x75),
    (0x41, 0x44, 0x87),
    (0x35, 0x5f, 0x8d),
    (0x2a, 0x78, 0x8e),
    (0x21, 0x91, 0x8c),
    (0x22, 0xa8, 0x84),
    (0x44, 0xbf, 0x70),
    (0x7a, 0xd1, 0x51),
    (0xbd, 0xdf, 0x26),
    (0xfd, 0xe7, 0x25),
];

/// Perceptual colour map, `t` in [0, 1] (clamped; NaN maps to the low end).
pub(crate) fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Categorical palette (Tableau 10, colour-blind tolerant).
// Tableau-10 plus two, so that up to 12 series (e.g. the caps of a sweep) stay distinct.
const PALETTE: [(u8, u8, u8); 12] = [
    (0x1f, 0x77, 0xb4),
    (0xff, 0x7f, 0x0e),
    (0x2c, 0xa0, 0x2c),
    (0xd6, 0x27, 0x28),
    (0x94, 0x67, 0xbd),
    (0x8c, 0x56, 0x4b),
    (0xe3, 0x77, 0xc2),
    (0x7f, 0x7f, 0x7f),
    (0xbc, 0xbd, 0x22),
    (0x17, 0xbe, 0xcf),
    (0x00, 0x00, 0x00),
    (0x9a, 0x6a, 0x00),
];

pub(crate) fn palette(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

pub(crate) const GRID_GREY: RGBColor = RGBColor(225, 225, 225);
pub(crate) const OUTSIDE_GREY: RGBColor = RGBColor(238, 238, 238);
pub(crate) const INVALID_GREY: RGBColor = RGBColor(150, 150, 150);

// ---------------------------------------------------------------------------
// Ranges and ticks
// ---------------------------------------------------------------------------

/// Min/max of the finite values, if any.
pub(crate) fn finite_bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Makes a usable axis range: widens a zero/negative span, then adds `frac`
/// of the span on both sides. Always returns finite `lo < hi`.
pub(crate) fn pad_range(range: Option<(f64, f64)>, frac: f64) -> (f64, f64) {
    let (mut lo, mut hi) = match range {
        Some((a, b)) if a.is_finite() && b.is_finite() => (a.min(b), a.max(b)),
        _ => return (0.0, 1.0),
    };
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= 1e-9 * scale || hi - lo < f64::MIN_POSITIVE * 1e6 {
        let half = if scale > 0.0 { 0.05 * scale } else { 0.5 };
        lo -= half;
        hi += half;
    } else {
        let pad = (hi - lo) * frac;
        lo -= pad;
        hi += pad;
    }
    (lo, hi)
}

/// Positive-only range for a log axis (from the positive finite values).
pub(crate) fn pad_log_range(range: Option<(f64, f64)>) -> (f64, f64) {
    match range {
        Some((lo, hi)) if lo > 0.0 && hi.is_finite() => {
            if hi / lo < 1.0 + 1e-9 {
                (lo / 2.0, hi * 2.0)
            } else {
                let f = (hi / lo).powf(0.04);
                (lo / f, hi * f)
            }
        }
        _ => (1.0, 10.0),
    }
}

/// Number of decimals needed to print the tick labels plotters will choose for
/// a linear f64 axis over `lo..hi` with at most `n` labels.
pub(crate) fn tick_decimals(lo: f64, hi: f64, n: usize) -> usize {
    let keys = RangedCoordf64::from(lo..hi).key_points(n.max(2));
    let step = keys
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|s| *s > 0.0)
        .fold(f64::INFINITY, f64::min);
    let step = if step.is_finite() {
        step
    } else {
        (hi - lo).abs()
    };
    if step > 0.0 && step.is_finite() {
        (-(step.log10() + 1e-9).floor()).clamp(0.0, 12.0) as usize
    } else {
        2
    }
}

/// Formats a tick value with a fixed number of decimals (large/small
/// magnitudes switch to scientific notation).
pub(crate) fn fmt_fixed(v: f64, decimals: usize, magnitude: f64) -> String {
    if magnitude >= 1e6 || (magnitude > 0.0 && magnitude < 1e-3) {
        return fmt_sci(v);
    }
    let s = format!("{:.*}", decimals, v);
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        // avoid "-0.00"
        return s.trim_start_matches('-').to_string();
    }
    s
}

fn fmt_sci(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let s = format!("{:.2e}", v);
    // 1.00e3 -> 1e3, 2.50e-4 -> 2.5e-4
    match s.split_once('e') {
        Some((m, e)) => {
            let m = m.trim_end_matches('0').trim_end_matches('.');
            format!("{m}e{e}")
        }
        None => s,
    }
}

/// Short general-purpose number format (3 significant digits), for log axes
/// and annotations.
pub(crate) fn fmt_general(v: f64) -> String {
    fmt_sig(v, 3)
}

/// Number with `sig` significant digits, trailing zeros trimmed.
pub(crate) fn fmt_sig(v: f64, sig: i32) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        return fmt_sci(v);
    }
    let decimals = if a == 0.0 {
        0
    } else {
        ((sig - 1) as f64 - a.log10().floor()).clamp(0.0, 8.0) as usize
    };
    let s = format!("{:.*}", decimals, v);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A tick-label formatter for a linear axis `lo..hi` with at most `n` labels.
pub(crate) fn linear_formatter(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String {
    let d = tick_decimals(lo, hi, n);
    let mag = lo.abs().max(hi.abs());
    move |v: &f64| fmt_fixed(*v, d, mag)
}

// ---------------------------------------------------------------------------
// Small drawing helpers
// ---------------------------------------------------------------------------

/// Draws `s` centred in `area` (used for titles).
pub(crate) fn draw_centered<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    style: &TextStyle,
) -> Result<()> {
    let (w, h) = area.dim_in_pixel();
    let style = style.pos(Pos::new(HPos::Center, VPos::Center));
    let s = fit_text(area, s, &style, w.saturating_sub(10));
    area.draw_text(&s, &style, (w as i32 / 2, h as i32 / 2))?;
    Ok(())
}

/// Shortens `s` with an ellipsis so it fits in `max_w` pixels.
pub(crate) fn fit_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    style: &TextStyle,
    max_w: u32,
) -> String {
    let width = |t: &str| {
        area.estimate_text_size(t, style)
            .map(|(w, _)| w)
            .unwrap_or(0)
    };
    if width(s) <= max_w {
        return s.to_string();
    }
    let chars: Vec<char> = s.chars().collect();
    let mut n = chars.len();
    while n > 0 {
        n -= 1;
        let t: String = chars[..n].iter().collect::<String>() + "…";
        if width(&t) <= max_w {
            return t;
        }
    }
    String::new()
}

/// Draws text at pixel `(x, y)` (top-left anchor) on a translucent white box,
/// shifted as needed to stay inside `area`.
pub(crate) fn draw_boxed_label<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    (x, y): (i32, i32),
    style: &TextStyle,
) -> Result<()> {
    if s.is_empty() {
        return Ok(());
    }
    let (aw, ah) = area.dim_in_pixel();
    let (tw, th) = area.estimate_text_size(s, style).unwrap_or((0, 0));
    let (tw, th) = (tw as i32, th as i32);
    let pad = 3;
    let x = x.clamp(pad, (aw as i32 - tw - pad).max(pad));
    let y = y.clamp(pad, (ah as i32 - th - pad).max(pad));
    area.draw(&Rectangle::new(
        [(x - pad, y - pad), (x + tw + pad, y + th + pad)],
        WHITE.mix(0.85).filled(),
    ))?;
    area.draw(&Rectangle::new(
        [(x - pad, y - pad), (x + tw + pad, y + th + pad)],
        BLACK.mix(0.4).stroke_width(1),
    ))?;
    area.draw_text(s, &style.pos(Pos::new(HPos::Left, VPos::Top)), (x, y))?;
    Ok(())
}

/// Draws a "no data" note in the middle of a plotting area.
pub(crate) fn draw_no_data<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    what: &str,
) -> Result<()> {
    let (w, h) = area.dim_in_pixel();
    let style = text(LABEL_PX)
        .color(&RGBColor(120, 120, 120))
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw_text(what, &style, (w as i32 / 2, h as i32 / 2))?;
    Ok(())
}

/// Filled diamond of half-size `r` px centred on the origin (for composing
/// with `EmptyElement`).
pub(crate) fn diamond(r: i32) -> Vec<(i32, i32)> {
    vec![(0, -r), (r, 0), (0, r), (-r, 0)]
}

/// Five-pointed star of outer radius `r` px centred on the origin.
pub(crate) fn star(r: f64) -> Vec<(i32, i32)> {
    (0..10)
        .map(|k| {
            let rad = if k % 2 == 0 { r } else { r * 0.45 };
            let a = -std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 5.0;
            (
                (rad * a.cos()).round() as i32,
                (rad * a.sin()).round() as i32,
            )
        })
        .collect()
}

/// Picks the legend corner covering the fewest of the given points, which are
/// in axis fractions (0..1 on both axes). `entries` sizes the legend box's height, `bw`
/// (axis fraction, see [`legend_width`]) its width.
pub(crate) fn pick_corner(
    points: impl Iterator<Item = (f64, f64)>,
    entries: usize,
    bw: f64,
) -> SeriesLabelPosition {
    pick_corner_counted(points, entries, bw).0
}

/// [`pick_corner`], with the share of the points that the chosen corner's box covers.
pub(crate) fn pick_corner_counted(
    points: impl Iterator<Item = (f64, f64)>,
    entries: usize,
    bw: f64,
) -> (SeriesLabelPosition, f64) {
    let bh = (0.065 * entries.max(1) as f64 + 0.05).min(0.9);
    let boxes = [
        (SeriesLabelPosition::UpperRight, 1.0 - bw, 1.0 - bh),
        (SeriesLabelPosition::UpperLeft, 0.0, 1.0 - bh),
        (SeriesLabelPosition::LowerRight, 1.0 - bw, 0.0),
        (SeriesLabelPosition::LowerLeft, 0.0, 0.0),
    ];
    let mut counts = [0usize; 4];
    let mut total = 0usize;
    for (u, v) in points {
        total += 1;
        for (k, (_, cx, cy)) in boxes.iter().enumerate() {
            if u >= *cx && u <= cx + bw && v >= *cy && v <= cy + bh {
                counts[k] += 1;
            }
        }
    }
    let best = (0..4).min_by_key(|&k| counts[k]).unwrap_or(0);
    let share = counts[best] as f64 / total.max(1) as f64;
    (boxes[best].0.clone(), share)
}

/// Width of the series legend as a fraction of a plot `plot_px` wide: the longest label at
/// the legend font (about 0.55 em a character) plus the sample line, margins and border, with
/// a sixth to spare; at most 0.42. (On the 900-px PNGs a 12-character legend is ~130 px.)
pub(crate) fn legend_width<'a>(labels: impl Iterator<Item = &'a str>, plot_px: u32) -> f64 {
    let chars = labels.map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    let px = 0.55 * LEGEND_PX * chars + 45.0;
    (1.15 * px / plot_px.max(1) as f64).min(0.42)
}

/// Unit inside the last `[...]` of an axis label, e.g. "kg" for "total mass [kg]".
pub(crate) fn unit_of(label: &str) -> Option<&str> {
    let start = label.rfind('[')?;
    let end = label[start..].find(']')? + start;
    let u = label[start + 1..end].trim();
    (!u.is_empty() && u != "-").then_some(u)
}

/// Tick values for a log axis over `lo..hi` (both > 0): `(labelled, minor)`.
/// Decades only when the range spans several; 1-2-5 (or 1..9) steps when it
/// spans less than about two decades.
pub(crate) fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (vec![], vec![]);
    }
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let inside = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
    let with = |mults: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| mults.iter().map(move |m| m * 10f64.powi(k)))
            .filter(inside)
            .collect()
    };
    let decades = with(&[1.0]);
    let all: Vec<f64> = with(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    if decades.len() >= 5 {
        let step = decades.len().div_ceil(10);
        let major: Vec<f64> = decades.iter().copied().step_by(step).collect();
        let minor = if decades.len() <= 6 { all } else { decades };
        (major, minor)
    } else {
        let major = with(&[1.0, 2.0, 5.0]);
        if major.len() >= 3 {
            (major, all)
        } else {
            (all.clone(), all)
        }
    }
}

/// Width of a y label area that fits the given tick labels and the rotated
/// axis description next to them (no large gap).
pub(crate) fn y_area_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    labels: impl Iterator<Item = String>,
) -> u32 {
    let style = text(TICK_PX);
    let w = labels
        .map(|l| {
            area.estimate_text_size(&l, &style)
                .map(|(w, _)| w)
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(0);
    w + 10 + (LABEL_PX * 1.3) as u32 + 12
}

/// Labels plotters will print on a linear axis `lo..hi` with at most `n` ticks.
pub(crate) fn linear_labels(lo: f64, hi: f64, n: usize) -> Vec<String> {
    let f = linear_formatter(lo, hi, n);
    RangedCoordf64::from(lo..hi)
        .key_points(n)
        .iter()
        .map(f)
        .collect()
}

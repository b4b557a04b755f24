//! Scalar fields over the 2-D workspace grid (w_x, w_y).

use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    draw_boxed_label, draw_centered, draw_no_data, finite_bounds, linear_formatter, linear_labels,
    pad_range, render, text, viridis, y_area_width, Figure, Marker, Paint, PlotError, Result,
    INVALID_GREY, LABEL_PX, LEGEND_PX, OUTSIDE_GREY, TICK_PX, TITLE_PX,
};

/// A scalar field sampled on a rectangular grid.
///
/// `values[iy * xs.len() + ix]` belongs to the cell centred at `(xs[ix], ys[iy])`
/// (row-major, rows along y). `None` marks a cell outside the workspace (drawn
/// light grey); `Some(NaN)` / `Some(inf)` marks a cell where the model gave no
/// finite value (drawn mid grey, listed under the colour bar).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Heatmap {
    pub title: String,
    /// e.g. "w_x [-]"
    pub x_label: String,
    /// e.g. "w_y [-]"
    pub y_label: String,
    /// Colour bar label with unit, e.g. "f1 [Hz]".
    pub colour_label: String,
    /// Column centres (ascending).
    pub xs: Vec<f64>,
    /// Row centres (ascending).
    pub ys: Vec<f64>,
    /// Row-major values, `xs.len() * ys.len()` of them.
    pub values: Vec<Option<f64>>,
    /// Fixed colour scale `(low, high)` so that several maps compare; values
    /// outside are clamped to the end colours. `None` = data min/max.
    pub range: Option<(f64, f64)>,
    /// Points to mark on the map (e.g. the worst pose), drawn as white circles
    /// with a boxed text label.
    pub markers: Vec<Marker>,
    /// A smooth field over a disk drawn instead of the cells (paper Fig. 9): the polar
    /// sectors coloured, contour lines with their values, the sample points as dots, the rim
    /// as a circle. The cells still set the axes' extent.
    pub polar: Option<Polar>,
}

/// A field on a polar grid of a disk centred at the origin: the centre's value, then `rings`
/// rings of `azimuths` values, ring `i` (1-based) at radius `s_max i / rings`, point `j` at
/// azimuth `2 pi j / azimuths`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Polar {
    pub s_max: f64,
    pub rings: usize,
    pub azimuths: usize,
    pub values: Vec<f64>,
    /// Sample points drawn as dots (e.g. the optimisation grid's poses).
    pub dots: Vec<(f64, f64)>,
}

impl Polar {
    fn at(&self, i: usize, j: usize) -> f64 {
        if i == 0 {
            self.values[0]
        } else {
            self.values[1 + (i - 1) * self.azimuths + j % self.azimuths]
        }
    }
    fn xy(&self, r: f64, phi: f64) -> (f64, f64) {
        (r * phi.cos(), r * phi.sin())
    }
    fn radius(&self, i: f64) -> f64 {
        self.s_max * i / self.rings as f64
    }
    fn angle(&self, j: f64) -> f64 {
        std::f64::consts::TAU * j / self.azimuths as f64
    }
    fn valid(&self) -> bool {
        self.rings > 0
            && self.azimuths >= 3
            && self.values.len() == 1 + self.rings * self.azimuths
            && self.s_max > 0.0
    }

    /// Contour segments of `level` by marching squares on the (ring, azimuth) grid, the
    /// centre counted as ring 0 at every azimuth; each segment's ends in (x, y).
    pub fn contour(&self, level: f64) -> Vec<[(f64, f64); 2]> {
        let mut out = Vec::new();
        if !self.valid() {
            return out;
        }
        for i in 0..self.rings {
            for j in 0..self.azimuths {
                // corners counter-clockwise in (ring, azimuth): (i, j) (i+1, j) (i+1, j+1) (i, j+1)
                let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
                let v = c.map(|(a, b)| self.at(a, b));
                if v.iter().any(|x| !x.is_finite()) {
                    continue;
                }
                let mut pts = Vec::with_capacity(4);
                for e in 0..4 {
                    let (a, b) = (e, (e + 1) % 4);
                    let (va, vb) = (v[a] - level, v[b] - level);
                    if (va < 0.0) != (vb < 0.0) {
                        let t = va / (va - vb);
                        let (ia, ja) = (c[a].0 as f64, c[a].1 as f64);
                        let (ib, jb) = (c[b].0 as f64, c[b].1 as f64);
                        let (ri, rj) = (ia + t * (ib - ia), ja + t * (jb - ja));
                        pts.push(self.xy(self.radius(ri), self.angle(rj)));
                    }
                }
                // 2 crossings: one segment; 4 (a saddle): pair them in order
                for pair in pts.chunks_exact(2) {
                    out.push([pair[0], pair[1]]);
                }
            }
        }
        out
    }
}

/// Renders one heatmap with its colour bar (900 x 650 px).
pub fn heatmap(map: &Heatmap) -> Result<Figure> {
    check_shape(map)?;
    render(900, 650, &Single(map))
}

/// Renders several heatmaps as panels of one image, `columns` panels per row
/// (e.g. f1..f4 as 2 x 2). Each panel has its own colour bar, unless every map
/// has the same fixed `range` and `colour_label`, in which case one shared bar
/// is drawn on the right. Panels are 800 x 600 px (665 x 600 px with a shared
/// bar, plus 175 px for the bar) under a 50 px title strip; `columns == 0` is
/// treated as 1 and `columns` is capped at the number of maps.
pub fn heatmap_grid(maps: &[Heatmap], columns: usize, title: &str) -> Result<Figure> {
    for m in maps {
        check_shape(m)?;
    }
    let columns = columns.max(1).min(maps.len().max(1));
    let rows = maps.len().div_ceil(columns).max(1);
    let shared = shared_range(maps);
    // Panels without their own bar are narrower by the bar's width.
    let (panel_w, bar_w) = if shared.is_some() {
        (PANEL_W - BAR_W + 40, BAR_W)
    } else {
        (PANEL_W, 0)
    };
    let width = columns as u32 * panel_w + bar_w;
    let height = GRID_TITLE_H + rows as u32 * PANEL_H;
    render(
        width,
        height,
        &Grid {
            maps,
            columns,
            title,
            shared,
        },
    )
}

const PANEL_W: u32 = 800;
const PANEL_H: u32 = 600;
const GRID_TITLE_H: u32 = 50;
const TITLE_H: u32 = 46;
/// Width of the colour-bar column (bar + ticks + label + swatches).
const BAR_W: u32 = 175;
const BAR_PLOT_W: u32 = 24;
const X_AREA: u32 = 52;
const MARGIN: u32 = 12;

fn check_shape(m: &Heatmap) -> Result<()> {
    if m.values.len() != m.xs.len() * m.ys.len() {
        return Err(PlotError::ShapeMismatch {
            title: m.title.clone(),
            values: m.values.len(),
            columns: m.xs.len(),
            rows: m.ys.len(),
        });
    }
    Ok(())
}

fn shared_range(maps: &[Heatmap]) -> Option<(f64, f64)> {
    let first = maps.first()?;
    let r = first.range?;
    if maps.len() > 1
        && maps
            .iter()
            .all(|m| m.range == Some(r) && m.colour_label == first.colour_label)
    {
        Some(r)
    } else {
        None
    }
}

/// Colour scale actually used: the fixed range, or the finite data min/max,
/// made non-degenerate.
pub(super) fn colour_range(m: &Heatmap) -> (f64, f64) {
    let polar = m
        .polar
        .iter()
        .filter(|p| p.valid())
        .flat_map(|p| p.values.iter());
    let data = finite_bounds(m.values.iter().flatten().chain(polar).copied());
    let r = match m.range {
        Some((a, b)) if a.is_finite() && b.is_finite() => Some((a.min(b), a.max(b))),
        _ => data,
    };
    match r {
        Some((a, b)) if b > a => (a, b),
        other => pad_range(other, 0.0),
    }
}

/// Cell edges `[lo, hi]` along one axis from the cell centres.
fn edges(c: &[f64], fallback_half: f64) -> Vec<Option<(f64, f64)>> {
    let n = c.len();
    (0..n)
        .map(|i| {
            let x = c[i];
            if !x.is_finite() {
                return None;
            }
            let prev = (i > 0).then(|| c[i - 1]).filter(|v| v.is_finite());
            let next = (i + 1 < n).then(|| c[i + 1]).filter(|v| v.is_finite());
            let (lo, hi) = match (prev, next) {
                (Some(p), Some(q)) => ((p + x) / 2.0, (x + q) / 2.0),
                (Some(p), None) => ((p + x) / 2.0, x + (x - p) / 2.0),
                (None, Some(q)) => (x - (q - x) / 2.0, (x + q) / 2.0),
                (None, None) => (x - fallback_half, x + fallback_half),
            };
            let (lo, hi) = (lo.min(hi), lo.max(hi));
            if hi - lo > 0.0 {
                Some((lo, hi))
            } else {
                Some((x - fallback_half, x + fallback_half))
            }
        })
        .collect()
}

fn typical_half(c: &[f64]) -> Option<f64> {
    let (lo, hi) = finite_bounds(c.iter().copied())?;
    let n = c.iter().filter(|v| v.is_finite()).count();
    (n > 1 && hi > lo).then(|| (hi - lo) / (n - 1) as f64 / 2.0)
}

fn fallback_half(own: &[f64], other: &[f64]) -> f64 {
    typical_half(own)
        .or_else(|| typical_half(other))
        .unwrap_or_else(|| {
            let m = finite_bounds(own.iter().copied())
                .map(|(a, b)| a.abs().max(b.abs()))
                .unwrap_or(0.0);
            if m > 0.0 {
                0.05 * m
            } else {
                0.5
            }
        })
}

struct Single<'a>(&'a Heatmap);

impl Paint for Single<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        paint_panel(root, self.0, true, TITLE_PX).map(|_| ())
    }
}

struct Grid<'a> {
    maps: &'a [Heatmap],
    columns: usize,
    title: &'a str,
    shared: Option<(f64, f64)>,
}

impl Paint for Grid<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (w, _) = root.dim_in_pixel();
        let (head, body) = root.split_vertically(GRID_TITLE_H);
        draw_centered(&head, self.title, &text(TITLE_PX + 2.0))?;
        if self.maps.is_empty() {
            return draw_no_data(&body, "no data");
        }
        let (panels, bar) = if self.shared.is_some() {
            let (p, b) = body.split_horizontally(w - BAR_W);
            (p, Some(b))
        } else {
            (body, None)
        };
        let rows = self.maps.len().div_ceil(self.columns);
        let cells = panels.split_evenly((rows, self.columns));
        let mut span: Option<(i32, i32)> = None;
        for (m, cell) in self.maps.iter().zip(cells.iter()) {
            let (t, b) = paint_panel(cell, m, self.shared.is_none(), TITLE_PX - 2.0)?;
            span = Some(span.map_or((t, b), |(t0, b0)| (t0.min(t), b0.max(b))));
        }
        if let (Some(bar), Some(range), Some((top, bottom))) = (bar, self.shared, span) {
            // Align the bar with the maps' plotting areas (first to last row).
            let base_y = bar.get_base_pixel().1;
            let y = (top - base_y - MARGIN as i32).max(0) as u32;
            let h = (bottom - top).max(20) as u32 + 2 * MARGIN + X_AREA;
            let area = bar.shrink((0, y), (BAR_W, h));
            let all = || self.maps.iter().flat_map(|m| m.values.iter());
            let info = BarInfo {
                outside: all().any(|v| v.is_none()),
                invalid: all().flatten().any(|v| !v.is_finite()),
                data: finite_bounds(all().flatten().copied()),
            };
            paint_colour_bar(&area, range, &self.maps[0].colour_label, &info)?;
        }
        Ok(())
    }
}

/// One heatmap: title strip, map with axes, optional colour bar on the right.
fn paint_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    m: &Heatmap,
    with_bar: bool,
    title_px: f64,
) -> Result<(i32, i32)> {
    let (head, body) = area.split_vertically(TITLE_H);
    draw_centered(&head, &m.title, &text(title_px))?;

    let (bw, bh) = body.dim_in_pixel();
    let bar_w = if with_bar { BAR_W } else { 0 };

    // Data extent from the cell edges (and markers).
    let ex = edges(&m.xs, fallback_half(&m.xs, &m.ys));
    let ey = edges(&m.ys, fallback_half(&m.ys, &m.xs));
    let xb = finite_bounds(
        ex.iter()
            .flatten()
            .flat_map(|&(a, b)| [a, b])
            .chain(m.markers.iter().map(|k| k.x)),
    );
    let yb = finite_bounds(
        ey.iter()
            .flatten()
            .flat_map(|&(a, b)| [a, b])
            .chain(m.markers.iter().map(|k| k.y)),
    );
    let (x0, x1) = pad_range(xb, 0.0);
    let (y0, y1) = pad_range(yb, 0.0);

    // Equal aspect ratio (w_x and w_y share a unit), unless the grid is very
    // elongated, in which case the map fills the available space.
    let y_area = y_area_width(&body, linear_labels(y0, y1, 7).into_iter());
    let avail_w = bw.saturating_sub(bar_w + y_area + 2 * MARGIN).max(50) as f64;
    let avail_h = bh.saturating_sub(X_AREA + 2 * MARGIN).max(50) as f64;
    let (dx, dy) = (x1 - x0, y1 - y0);
    let ratio = dx / dy;
    let (pw, ph) = if (1.0 / 3.0..=3.0).contains(&ratio) {
        let s = (avail_w / dx).min(avail_h / dy);
        ((dx * s).round(), (dy * s).round())
    } else {
        (avail_w, avail_h)
    };
    let chart_w = pw as u32 + y_area + 2 * MARGIN;
    let chart_h = ph as u32 + X_AREA + 2 * MARGIN;
    let group_w = chart_w + bar_w;
    let left = bw.saturating_sub(group_w) / 2;
    let top = bh.saturating_sub(chart_h) / 2;
    let chart_area = body.clone().shrink((left, top), (chart_w, chart_h));

    let (lo, hi) = colour_range(m);
    let n_ticks = 7;
    let fx = linear_formatter(x0, x1, n_ticks);
    let fy = linear_formatter(y0, y1, n_ticks);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(MARGIN)
        .x_label_area_size(X_AREA)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(n_ticks)
        .y_labels(n_ticks)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style(text(TICK_PX))
        .axis_desc_style(text(LABEL_PX))
        .x_desc(m.x_label.as_str())
        .y_desc(m.y_label.as_str())
        .draw()?;

    let nx = m.xs.len();
    let mut cells = Vec::with_capacity(m.values.len());
    for (iy, ey) in ey.iter().enumerate() {
        let Some((ya, yb)) = *ey else { continue };
        for (ix, ex) in ex.iter().enumerate() {
            let Some((xa, xb)) = *ex else { continue };
            let colour = match m.values[iy * nx + ix] {
                None => OUTSIDE_GREY,
                Some(v) if !v.is_finite() => INVALID_GREY,
                Some(v) => viridis((v - lo) / (hi - lo)),
            };
            cells.push(Rectangle::new([(xa, ya), (xb, yb)], colour.filled()));
        }
    }
    let has_finite = m.values.iter().flatten().any(|v| v.is_finite());
    // The markers' label boxes, placed first (in the plot's pixels): the contour labels keep
    // clear of them and of the markers. A label that would cover an earlier one goes below it.
    let plot = chart.plotting_area().strip_coord_spec();
    let (base_x, base_y) = chart.plotting_area().get_base_pixel();
    let (pw_i, ph_i) = plot.dim_in_pixel();
    let mut taken: Vec<(i32, i32, i32, i32)> = Vec::new();
    let mut marker_boxes: Vec<(i32, i32, i32, i32)> = Vec::new();
    let markers: Vec<&Marker> = m
        .markers
        .iter()
        .filter(|k| k.x.is_finite() && k.y.is_finite())
        .collect();
    let mut boxes: Vec<Option<(i32, i32, i32, i32)>> = Vec::with_capacity(markers.len());
    for k in &markers {
        let (px, py) = chart.backend_coord(&(k.x, k.y));
        let (px, py) = (px - base_x, py - base_y);
        // the marker itself (its circle of radius 7 and its 2-pixel stroke)
        marker_boxes.push((px - 9, py - 9, 19, 19));
        if k.label.is_empty() {
            boxes.push(None);
            continue;
        }
        let (tw, th) = plot
            .estimate_text_size(&k.label, &text(LEGEND_PX))
            .unwrap_or((0, 0));
        let b = place_label(
            (px, py),
            (tw as i32, th as i32),
            (pw_i as i32, ph_i as i32),
            &taken,
        );
        taken.push(b);
        boxes.push(Some(b));
    }
    let keep_clear: Vec<(i32, i32, i32, i32)> =
        taken.iter().chain(&marker_boxes).copied().collect();
    match m.polar.as_ref().filter(|p| p.valid()) {
        None => {
            chart.draw_series(cells)?;
        }
        Some(p) => {
            // outside the disk: the cells' grey; inside, the sectors
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x1, y1)],
                OUTSIDE_GREY.filled(),
            )))?;
            draw_polar(&mut chart, p, lo, hi, &keep_clear)?;
        }
    }
    // Frame the plotting area so the map edge reads clearly.
    chart.draw_series(std::iter::once(Rectangle::new(
        [(x0, y0), (x1, y1)],
        BLACK.stroke_width(1),
    )))?;
    if !has_finite {
        draw_no_data(
            &chart.plotting_area().strip_coord_spec(),
            "no finite values",
        )?;
    }

    let ys = chart.plotting_area().get_pixel_range().1;
    let plot_span = (ys.start, ys.end);

    // Markers, and their labels where they were placed.
    for (k, b) in markers.iter().zip(&boxes) {
        chart.draw_series(std::iter::once(
            EmptyElement::at((k.x, k.y))
                + Circle::new((0, 0), 7, WHITE.filled())
                + Circle::new((0, 0), 7, BLACK.stroke_width(2))
                + Circle::new((0, 0), 2, BLACK.filled()),
        ))?;
        if let Some((lx, ly, _, _)) = *b {
            draw_boxed_label(&plot, &k.label, (lx, ly), &text(LEGEND_PX))?;
        }
    }

    if with_bar {
        let bar_area = body.shrink((left + chart_w, top), (BAR_W, chart_h));
        let info = BarInfo {
            outside: m.values.iter().any(|v| v.is_none()),
            invalid: m.values.iter().flatten().any(|v| !v.is_finite()),
            data: finite_bounds(m.values.iter().flatten().copied()),
        };
        paint_colour_bar(&bar_area, (lo, hi), &m.colour_label, &info)?;
    }
    Ok(plot_span)
}

/// The polar field's sectors, contour lines with values, dots and rim on `chart`.
fn draw_polar<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    p: &Polar,
    lo: f64,
    hi: f64,
    keep_clear: &[(i32, i32, i32, i32)],
) -> Result<()> {
    let colour = |v: f64| {
        if v.is_finite() {
            viridis((v - lo) / (hi - lo))
        } else {
            INVALID_GREY
        }
    };
    let mut sectors = Vec::with_capacity(p.rings * p.azimuths);
    for i in 0..p.rings {
        for j in 0..p.azimuths {
            let v = [
                p.at(i, j),
                p.at(i + 1, j),
                p.at(i + 1, j + 1),
                p.at(i, j + 1),
            ];
            let mean = v.iter().sum::<f64>() / 4.0;
            let (r0, r1) = (p.radius(i as f64), p.radius(i as f64 + 1.0));
            let (a0, a1) = (p.angle(j as f64), p.angle(j as f64 + 1.0));
            // a sliver of overlap hides the seams between neighbouring polygons
            let (a0, a1) = (a0 - 0.002, a1 + 0.002);
            let pts = vec![p.xy(r0, a0), p.xy(r1, a0), p.xy(r1, a1), p.xy(r0, a1)];
            sectors.push(Polygon::new(pts, colour(mean).filled()));
        }
    }
    chart.draw_series(sectors)?;
    // contour lines at round values, each labelled once where it runs about two thirds out
    // (on the right if it can), clear of the markers, their labels and the other values
    let area = chart.plotting_area().strip_coord_spec();
    let (base_x, base_y) = chart.plotting_area().get_base_pixel();
    let mut taken: Vec<(i32, i32, i32, i32)> = keep_clear.to_vec();
    let finite: Vec<f64> = p.values.iter().copied().filter(|v| v.is_finite()).collect();
    if let Some((vmin, vmax)) = finite_bounds(finite.iter().copied()) {
        let (levels, decimals) = contour_levels(vmin, vmax, 8);
        for level in levels {
            let segs = p.contour(level);
            if segs.is_empty() {
                continue;
            }
            let ink = RGBColor(255, 255, 255).mix(0.85);
            chart.draw_series(
                segs.iter()
                    .map(|s| PathElement::new(vec![s[0], s[1]], ink.stroke_width(1))),
            )?;
            // the label where the line runs about two thirds out, on the right if it can
            let score = |q: &(f64, f64)| {
                let r = q.0.hypot(q.1) / p.s_max;
                (r - 0.65).abs() - 0.2 * (q.0 / p.s_max)
            };
            let mut at: Vec<(f64, f64)> = segs
                .iter()
                .map(|s| ((s[0].0 + s[1].0) / 2.0, (s[0].1 + s[1].1) / 2.0))
                .collect();
            at.sort_by(|a, b| score(a).total_cmp(&score(b)));
            let label = format!("{level:.decimals$}");
            let style = text(LEGEND_PX + 1.0).pos(Pos::new(HPos::Center, VPos::Center));
            let (tw, th) = area.estimate_text_size(&label, &style).unwrap_or((0, 0));
            let centres: Vec<(i32, i32)> = at
                .iter()
                .map(|q| {
                    let (x, y) = chart.backend_coord(q);
                    (x - base_x, y - base_y)
                })
                .collect();
            // (no free place: the line goes unlabelled; the colour bar still reads it)
            let Some(pick) = free_label_at(&centres, (tw as i32, th as i32), &taken) else {
                continue;
            };
            let (cx, cy) = centres[pick];
            taken.push(label_box((cx, cy), (tw as i32, th as i32)));
            let at = at[pick];
            // a white halo, then black: readable on every colour of the scale
            for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                chart.draw_series(std::iter::once(
                    EmptyElement::at(at) + Text::new(label.clone(), (dx, dy), style.color(&WHITE)),
                ))?;
            }
            chart.draw_series(std::iter::once(
                EmptyElement::at(at) + Text::new(label, (0, 0), style.color(&BLACK)),
            ))?;
        }
    }
    chart.draw_series(
        p.dots
            .iter()
            .map(|&d| Circle::new(d, 2, BLACK.mix(0.7).filled())),
    )?;
    let rim: Vec<(f64, f64)> = (0..=360)
        .map(|k| p.xy(p.s_max, (k as f64).to_radians()))
        .collect();
    chart.draw_series(std::iter::once(PathElement::new(
        rim,
        BLACK.stroke_width(2),
    )))?;
    Ok(())
}

/// About `n` round contour values strictly inside `(lo, hi)`, and the decimals that print
/// their step exactly (2.5 needs one: "182.5", not "182").
pub(super) fn contour_levels(lo: f64, hi: f64, n: usize) -> (Vec<f64>, usize) {
    if !(hi > lo) {
        return (vec![], 0);
    }
    let raw = (hi - lo) / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|k| k * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut v = Vec::new();
    let mut k = (lo / step).floor() + 1.0;
    while k * step < hi {
        v.push(k * step);
        k += 1.0;
    }
    let mut decimals = 0usize;
    while decimals < 6
        && ((step * 10f64.powi(decimals as i32)).round() - step * 10f64.powi(decimals as i32)).abs()
            > 1e-9
    {
        decimals += 1;
    }
    (v, decimals)
}

/// The box (left, top, width, height) of a text of size `t` centred at `c` in pixels, with
/// two pixels around it (the one-pixel halo and a pixel of air).
fn label_box(c: (i32, i32), t: (i32, i32)) -> (i32, i32, i32, i32) {
    (c.0 - t.0 / 2 - 2, c.1 - t.1 / 2 - 2, t.0 + 4, t.1 + 4)
}

/// The first of the candidate centres `centres` (in order of preference) where a text of
/// size `t` covers none of the boxes `taken`, or `None`.
fn free_label_at(
    centres: &[(i32, i32)],
    t: (i32, i32),
    taken: &[(i32, i32, i32, i32)],
) -> Option<usize> {
    centres.iter().position(|&c| {
        let b = label_box(c, t);
        !taken.iter().any(|q| boxes_overlap(b, q))
    })
}

/// Whether two boxes (left, top, width, height) in pixels cover a common pixel.
fn boxes_overlap(a: (i32, i32, i32, i32), b: &(i32, i32, i32, i32)) -> bool {
    a.0 < b.0 + b.2 && b.0 < a.0 + a.2 && a.1 < b.1 + b.3 && b.1 < a.1 + a.3
}

/// Where a marker's label box goes (top-left corner, width, height), the marker at `p` in the
/// plot's pixels, the text `t` (width, height) in a plot of size `plot`: beside the marker
/// (right, else left), else just above or below it, else the nearest free row above or below,
/// so that no two labels cover each other. Positions are kept inside the plot as
/// [`draw_boxed_label`] keeps them, so the box checked is the box drawn.
fn place_label(
    p: (i32, i32),
    t: (i32, i32),
    plot: (i32, i32),
    taken: &[(i32, i32, i32, i32)],
) -> (i32, i32, i32, i32) {
    const PAD: i32 = 3;
    let (px, py) = p;
    let (tw, th) = t;
    let (plot_w, plot_h) = plot;
    let right = px + 14;
    let left = px - 14 - tw;
    let fits_right = right + tw + 6 < plot_w;
    let (w, h) = (tw + 8, th + 6);
    let y_max = (plot_h - th - PAD).max(PAD);
    let inside = |x: i32, y: i32| {
        (
            x.clamp(PAD, (plot_w - tw - PAD).max(PAD)),
            y.clamp(PAD, y_max),
        )
    };
    let free = |(lx, ly): (i32, i32)| !taken.iter().any(|q| boxes_overlap((lx, ly, w, h), q));
    let ly0 = py - th / 2;
    let side = if fits_right { right } else { left };
    let beside = [
        (right, ly0, fits_right),
        (left, ly0, left >= 0),
        (side, ly0 - h + 2, true),
        (side, ly0 + h - 2, true),
    ]
    .into_iter()
    .filter(|&(_, _, ok)| ok)
    .map(|(x, y, _)| inside(x, y));
    // then rows further away, nearest first, as long as they lie inside the plot
    let rows = (1..)
        .map(|k| k * (h + 2))
        .take_while(|d| ly0 - d >= PAD || ly0 + d <= y_max)
        .flat_map(|d| [ly0 + d, ly0 - d])
        .filter(|&y| (PAD..=y_max).contains(&y))
        .map(|y| inside(side, y));
    let (lx, ly) = beside
        .chain(rows)
        .find(|&q| free(q))
        .unwrap_or_else(|| inside(side, ly0));
    (lx, ly, w, h)
}

/// What the colour bar needs to know about the data beyond its range.
struct BarInfo {
    /// Some cells are outside the workspace (`None`).
    outside: bool,
    /// Some cells have non-finite values.
    invalid: bool,
    /// Finite data min/max (to flag values clamped by a fixed range).
    data: Option<(f64, f64)>,
}

/// Vertical colour bar with ticks and label, plus swatches for the grey cells.
/// `area` has the same height as the map chart so the bar aligns with the map.
fn paint_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (lo, hi): (f64, f64),
    label: &str,
    info: &BarInfo,
) -> Result<()> {
    let (lo, hi) = if hi > lo && lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        pad_range(Some((lo, hi)), 0.0)
    };
    let n_ticks = 8;
    let fmt = linear_formatter(lo, hi, n_ticks);
    let right = BAR_W - 12 - BAR_PLOT_W;
    let mut chart = ChartBuilder::on(area)
        .margin_top(MARGIN)
        .margin_bottom(MARGIN + X_AREA)
        .margin_left(12)
        .right_y_label_area_size(right)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .set_all_tick_mark_size(6)
        .x_labels(0)
        .y_labels(n_ticks)
        .y_label_formatter(&fmt)
        .label_style(text(TICK_PX))
        .draw()?;
    let steps = 128;
    let h = (hi - lo) / steps as f64;
    chart.draw_series((0..steps).map(|i| {
        let a = lo + i as f64 * h;
        Rectangle::new(
            [(0.0, a), (1.0, a + h)],
            viridis((i as f64 + 0.5) / steps as f64).filled(),
        )
    }))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    )))?;

    // Bar label, rotated like the map's y label, just right of the tick labels.
    let keys = RangedCoordf64::from(lo..hi).key_points(n_ticks);
    let tick_w = keys
        .iter()
        .map(|v| {
            area.estimate_text_size(&fmt(v), &text(TICK_PX))
                .map(|(w, _)| w)
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(0) as i32;
    let (_, ah) = area.dim_in_pixel();
    let plot_mid = (MARGIN as i32 + (ah - X_AREA - MARGIN) as i32) / 2;
    let label_x = 12 + BAR_PLOT_W as i32 + 10 + tick_w + 14;
    let label_style = text(LABEL_PX)
        .transform(FontTransform::Rotate270)
        .pos(Pos::new(HPos::Center, VPos::Top));
    area.draw_text(label, &label_style, (label_x, plot_mid))?;

    // Triangles at the ends of the bar when data lie beyond a fixed range
    // (those cells are drawn in the end colour).
    let (bx0, bx1) = (12, 12 + BAR_PLOT_W as i32);
    let (by0, by1) = (MARGIN as i32, (ah - MARGIN - X_AREA) as i32);
    let tol = 1e-9 * (hi - lo);
    let (below, above) = match info.data {
        Some((dmin, dmax)) => (dmin < lo - tol, dmax > hi + tol),
        None => (false, false),
    };
    let tri = |apex: i32, base: i32| vec![(bx0, base), (bx1, base), ((bx0 + bx1) / 2, apex)];
    if above {
        let t = tri(by0 - 11, by0);
        area.draw(&Polygon::new(t.clone(), viridis(1.0).filled()))?;
        area.draw(&PathElement::new(
            [t.clone(), vec![t[0]]].concat(),
            BLACK.stroke_width(1),
        ))?;
    }
    if below {
        let t = tri(by1 + 11, by1);
        area.draw(&Polygon::new(t.clone(), viridis(0.0).filled()))?;
        area.draw(&PathElement::new(
            [t.clone(), vec![t[0]]].concat(),
            BLACK.stroke_width(1),
        ))?;
    }

    // Swatches explaining the grey cells, below the bar.
    let mut y = by1 + if below { 30 } else { 16 };
    let style = text(TICK_PX - 1.0).pos(Pos::new(HPos::Left, VPos::Center));
    for (show, colour, what) in [
        (info.outside, OUTSIDE_GREY, "outside workspace"),
        (info.invalid, INVALID_GREY, "no value (NaN)"),
    ] {
        if !show {
            continue;
        }
        area.draw(&Rectangle::new([(12, y - 7), (26, y + 7)], colour.filled()))?;
        area.draw(&Rectangle::new(
            [(12, y - 7), (26, y + 7)],
            BLACK.mix(0.5).stroke_width(1),
        ))?;
        area.draw_text(what, &style, (32, y))?;
        y += 22;
    }
    Ok(())
}

#[cfg(test)]
mod label_tests {
    use super::{free_label_at, label_box, place_label};

    // (the tests' own overlap rule, written apart from the code's `boxes_overlap`)
    fn overlap(a: (i32, i32, i32, i32), b: (i32, i32, i32, i32)) -> bool {
        a.0 < b.0 + b.2 && b.0 < a.0 + a.2 && a.1 < b.1 + b.3 && b.1 < a.1 + a.3
    }

    /// A lone label sits right of its marker; a long label whose right side is taken by a
    /// neighbour's, with no room on the left, goes just above; a third at the same spot
    /// finds the remaining place. No two boxes overlap.
    #[test]
    fn marker_labels_do_not_cover_each_other() {
        let plot = (500, 400);
        let a = place_label((330, 40), (20, 14), plot, &[]);
        assert_eq!((a.0, a.1), (344, 33));
        let b = place_label((220, 34), (220, 14), plot, &[a]);
        assert!(!overlap(a, b), "{a:?} {b:?}");
        assert!(b.1 < 34 - 7, "above its marker: {b:?}");
        let c = place_label((220, 34), (220, 14), plot, &[a, b]);
        assert!(!overlap(a, c) && !overlap(b, c), "{c:?}");
        // near the right edge the label goes left
        let d = place_label((490, 200), (60, 14), plot, &[]);
        assert_eq!(d.0, 490 - 14 - 60);
    }

    /// A contour's value goes to its first preferred place that covers no marker, marker label
    /// or earlier value: the first place under a marker's label is passed over, the second
    /// (clear by a pixel beyond the halo) taken; where every place is covered, none.
    #[test]
    fn contour_values_keep_clear_of_markers_and_each_other() {
        let t = (20, 10);
        // a marker label box over (100..180, 50..70)
        let taken = vec![(100, 50, 80, 20)];
        // at (150, 60) inside it; at (150, 85) its box (138..162, 78..92) is clear of it
        assert_eq!(free_label_at(&[(150, 60), (150, 85)], t, &taken), Some(1));
        // the value's box with its halo spans y - 7 .. y + 7: at y = 76 it covers the label's
        // last row (69), at 77 it starts where the label ends
        assert_eq!(free_label_at(&[(150, 76)], t, &taken), None);
        assert_eq!(free_label_at(&[(150, 77)], t, &taken), Some(0));
        // a second value at the first's place is passed over
        let mut taken = taken;
        taken.push(label_box((150, 85), t));
        assert_eq!(free_label_at(&[(150, 85), (150, 60)], t, &taken), None);
        assert_eq!(free_label_at(&[(150, 85), (300, 85)], t, &taken), Some(1));
    }

    /// At the bottom edge, where the drawing clamps a box into the plot, three labels of
    /// markers at one point still find three free places inside it.
    #[test]
    fn labels_at_the_plot_edge_stay_inside_and_apart() {
        let plot = (500, 400);
        let mut taken = Vec::new();
        for _ in 0..3 {
            let q = place_label((250, 398), (200, 14), plot, &taken);
            assert!(q.1 >= 3 && q.1 <= 400 - 14 - 3, "inside: {q:?}");
            assert!(taken.iter().all(|&t| !overlap(t, q)), "{q:?} vs {taken:?}");
            taken.push(q);
        }
    }
}

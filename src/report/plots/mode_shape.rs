//! Mode shapes of a 3-D frame as three orthographic views.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    draw_centered, draw_no_data, finite_bounds, linear_formatter, pad_range, render, text, Figure,
    Paint, Result, GRID_GREY, LABEL_PX, LEGEND_PX, TICK_PX, TITLE_PX,
};

/// One mode shape of a 3-D frame (coordinates in m).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModeShape {
    /// e.g. "Mode 1: 85.93 Hz — sub-plate I about w"
    pub title: String,
    /// Undeformed frame as line segments `[start, end]`, each `[x, y, z]`;
    /// drawn thin grey.
    pub undeformed: Vec<[[f64; 3]; 2]>,
    /// Deformed frame (the scaled mode added to the geometry); drawn in red.
    pub deformed: Vec<[[f64; 3]; 2]>,
    /// Joints / rigid-body reference points (at their displaced positions);
    /// drawn as dark dots.
    pub points: Vec<[f64; 3]>,
    /// Component names at undeformed positions (e.g. "component A" at its centroid), written
    /// beside the frame in every view.
    pub labels: Vec<([f64; 3], String)>,
    /// Half-extents along x, y, z of each undeformed segment's section (parallel to
    /// `undeformed`; empty or zero: drawn as a line): the undeformed members are drawn as
    /// light bands as deep as their sections in each view.
    pub half_extents: Vec<[f64; 3]>,
}

/// Renders one mode: title, then front (x-z), side (y-z) and top (x-y) views
/// side by side, all at the same scale with equal aspect ratio, and a legend
/// strip at the bottom (1350 x 570 px).
pub fn mode_shape_plot(mode: &ModeShape) -> Result<Figure> {
    render(WIDTH, TITLE_H + ROW_H + LEGEND_H, &Single(mode))
}

/// Renders several modes in one image: one row per mode (row title = mode
/// title) with the same three views, all views of all modes at one common
/// scale; overall title on top, legend strip at the bottom
/// (1350 x (100 + 500 n) px).
pub fn mode_shape_grid(modes: &[ModeShape], title: &str) -> Result<Figure> {
    let rows = modes.len().max(1) as u32;
    render(
        WIDTH,
        TITLE_H + rows * (ROW_TITLE_H + ROW_H) + LEGEND_H,
        &Grid { modes, title },
    )
}

const WIDTH: u32 = 1350;
const TITLE_H: u32 = 50;
const ROW_TITLE_H: u32 = 30;
const ROW_H: u32 = 470;
const LEGEND_H: u32 = 50;
const CAPTION_H: u32 = 26;
const Y_AREA: u32 = 66;
const X_AREA: u32 = 48;
const MARGIN: u32 = 10;

/// The undeformed members' bands (their section depth in the view).
const SECTION: RGBColor = RGBColor(214, 214, 214);
/// The undeformed members' axes, drawn over the mode.
const UNDEFORMED_AXIS: RGBColor = RGBColor(90, 90, 90);
const DEFORMED: RGBColor = RGBColor(0xd6, 0x27, 0x28);
const POINT: RGBColor = RGBColor(30, 30, 30);
const LABEL: RGBColor = RGBColor(40, 70, 140);

/// (caption, horizontal axis index, vertical axis index)
const VIEWS: [(&str, usize, usize); 3] = [
    ("front view (x–z)", 0, 2),
    ("side view (y–z)", 1, 2),
    ("top view (x–y)", 0, 1),
];
const AXIS_NAMES: [&str; 3] = ["x [m]", "y [m]", "z [m]"];

fn coords(m: &ModeShape) -> impl Iterator<Item = [f64; 3]> + '_ {
    m.undeformed
        .iter()
        .chain(m.deformed.iter())
        .flat_map(|s| s.iter().copied())
        .chain(m.points.iter().copied())
        .filter(|p| p.iter().all(|v| v.is_finite()))
}

/// Per-axis (centre, span) over all modes, padded, never zero.
fn extent<'a>(modes: impl Iterator<Item = &'a ModeShape> + Clone) -> ([f64; 3], [f64; 3], bool) {
    let mut centre = [0.0; 3];
    let mut span = [0.0; 3];
    let mut any = false;
    for k in 0..3 {
        let b = finite_bounds(modes.clone().flat_map(coords).map(|p| p[k]));
        any |= b.is_some();
        let (lo, hi) = b.unwrap_or((-0.5, 0.5));
        centre[k] = (lo + hi) / 2.0;
        span[k] = hi - lo;
    }
    let max_span = span.iter().copied().fold(0.0, f64::max);
    let min_span = if max_span > 0.0 { max_span * 0.1 } else { 1.0 };
    for s in &mut span {
        *s = s.max(min_span) * 1.12;
    }
    (centre, span, any)
}

/// Pixel size of a view's plotting area for a view panel of `panel` pixels.
fn plot_px(panel: (u32, u32)) -> (f64, f64) {
    let w = panel.0.saturating_sub(Y_AREA + 2 * MARGIN).max(20);
    let h = panel
        .1
        .saturating_sub(CAPTION_H + X_AREA + 2 * MARGIN)
        .max(20);
    (w as f64, h as f64)
}

/// Common scale (pixels per metre) so every view fits its panel.
fn common_scale(span: &[f64; 3], panel: (u32, u32)) -> f64 {
    let (pw, ph) = plot_px(panel);
    VIEWS
        .iter()
        .map(|&(_, u, v)| (pw / span[u]).min(ph / span[v]))
        .fold(f64::INFINITY, f64::min)
}

/// A label's text box in model units: left edge, centre height, width, half height.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LabelBox {
    x: f64,
    y: f64,
    w: f64,
    hh: f64,
}

impl LabelBox {
    /// Distance from the box to the segment a-b (0 where they meet).
    fn segment_distance(&self, a: (f64, f64), b: (f64, f64)) -> f64 {
        let (x0, x1, y0, y1) = (self.x, self.x + self.w, self.y - self.hh, self.y + self.hh);
        let inside = |p: (f64, f64)| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1;
        if inside(a) || inside(b) {
            return 0.0;
        }
        let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)];
        let mut d = f64::INFINITY;
        for k in 0..4 {
            let (c, e) = (corners[k], corners[(k + 1) % 4]);
            if segments_cross(a, b, c, e) {
                return 0.0;
            }
            d = d.min(point_segment(c, a, b)).min(point_segment(a, c, e));
            d = d.min(point_segment(b, c, e));
        }
        d
    }

    fn overlaps(&self, o: &LabelBox, pad: f64) -> bool {
        self.x < o.x + o.w + pad
            && o.x < self.x + self.w + pad
            && (self.y - o.y).abs() < self.hh + o.hh + pad
    }
}

fn point_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (du, dv) = (b.0 - a.0, b.1 - a.1);
    let l2 = du * du + dv * dv;
    let t = if l2 > 0.0 {
        (((p.0 - a.0) * du + (p.1 - a.1) * dv) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.0 - a.0 - t * du).hypot(p.1 - a.1 - t * dv)
}

fn segments_cross(a: (f64, f64), b: (f64, f64), c: (f64, f64), d: (f64, f64)) -> bool {
    let orient = |p: (f64, f64), q: (f64, f64), r: (f64, f64)| {
        (q.0 - p.0) * (r.1 - p.1) - (q.1 - p.1) * (r.0 - p.0)
    };
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    o1 * o2 < 0.0 && o3 * o4 < 0.0
}

/// Where each label's text goes: the first of a ring of candidate places around its point
/// (nearest first) whose box keeps clear of every member (`members`: segments with the
/// half depth they are drawn with, model units), of the labels placed before it and of the
/// panel's edges (`bounds`: u0, u1, v0, v1). Where no candidate is clear, the one that keeps
/// farthest from the members. `scale`: pixels per model unit; `px`: the font size.
fn place_labels(
    labels: &[((f64, f64), String)],
    members: &[((f64, f64), (f64, f64), f64)],
    bounds: (f64, f64, f64, f64),
    scale: f64,
    px: f64,
) -> Vec<LabelBox> {
    let pad = 3.0 / scale;
    let mut placed: Vec<LabelBox> = Vec::new();
    for ((x, y), name) in labels {
        let w = name.chars().count() as f64 * 0.55 * px / scale;
        let hh = 0.65 * px / scale;
        let mut best: Option<(f64, LabelBox)> = None;
        'search: for dist in [
            10.0, 20.0, 32.0, 46.0, 62.0, 80.0, 100.0, 125.0, 155.0, 190.0, 230.0, 280.0,
        ] {
            for k in 0..24 {
                // up-right first, then around
                let a = std::f64::consts::FRAC_PI_4 + std::f64::consts::TAU * k as f64 / 24.0;
                let (c, s) = (a.cos(), a.sin());
                let r = dist / scale;
                let cx = x + c * (r + w / 2.0);
                let cy = y + s * (r + hh);
                let b = LabelBox {
                    x: cx - w / 2.0,
                    y: cy,
                    w,
                    hh,
                };
                let inside = b.x >= bounds.0 + pad
                    && b.x + w <= bounds.1 - pad
                    && b.y - hh >= bounds.2 + pad
                    && b.y + hh <= bounds.3 - pad;
                if !inside || placed.iter().any(|o| b.overlaps(o, pad)) {
                    continue;
                }
                let clear = members
                    .iter()
                    .map(|&(p, q, half)| b.segment_distance(p, q) - half - pad)
                    .fold(f64::INFINITY, f64::min);
                if clear > 0.0 {
                    best = Some((clear, b));
                    break 'search;
                }
                if best.as_ref().is_none_or(|(c0, _)| clear > *c0) {
                    best = Some((clear, b));
                }
            }
        }
        placed.push(best.map_or(
            LabelBox {
                x: *x,
                y: *y,
                w,
                hh,
            },
            |(_, b)| b,
        ));
    }
    placed
}

struct Single<'a>(&'a ModeShape);

impl Paint for Single<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (head, rest) = root.split_vertically(TITLE_H);
        draw_centered(&head, &self.0.title, &text(TITLE_PX))?;
        let (row, legend) = rest.split_vertically(ROW_H);
        let (centre, span, _) = extent(std::iter::once(self.0));
        paint_row(&row, self.0, centre, span)?;
        paint_legend(&legend, self.0)
    }
}

struct Grid<'a> {
    modes: &'a [ModeShape],
    title: &'a str,
}

impl Paint for Grid<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (head, rest) = root.split_vertically(TITLE_H);
        draw_centered(&head, self.title, &text(TITLE_PX + 2.0))?;
        let (_, rh) = rest.dim_in_pixel();
        let (body, legend) = rest.split_vertically(rh - LEGEND_H);
        if self.modes.is_empty() {
            return draw_no_data(&body, "no modes");
        }
        let (centre, span, _) = extent(self.modes.iter());
        let rows = body.split_evenly((self.modes.len(), 1));
        for (m, area) in self.modes.iter().zip(rows.iter()) {
            let (t, row) = area.split_vertically(ROW_TITLE_H);
            // Thin separator above each row title.
            let (tw, _) = t.dim_in_pixel();
            t.draw(&PathElement::new(
                vec![(20, 1), (tw as i32 - 20, 1)],
                GRID_GREY.stroke_width(1),
            ))?;
            draw_centered(&t, &m.title, &text(TITLE_PX - 3.0))?;
            paint_row(&row, m, centre, span)?;
        }
        let merged = ModeShape {
            points: self
                .modes
                .iter()
                .flat_map(|m| m.points.iter().copied())
                .take(1)
                .collect(),
            ..ModeShape::default()
        };
        paint_legend(&legend, &merged)
    }
}

fn paint_row<DB: DrawingBackend>(
    row: &DrawingArea<DB, Shift>,
    m: &ModeShape,
    centre: [f64; 3],
    span: [f64; 3],
) -> Result<()> {
    let panels = row.split_evenly((1, 3));
    let panel = panels[0].dim_in_pixel();
    let scale = common_scale(&span, panel);
    let empty = coords(m).next().is_none();
    for (area, &(caption, u, v)) in panels.iter().zip(VIEWS.iter()) {
        let (cap, chart_area) = area.split_vertically(CAPTION_H);
        draw_centered(&cap, caption, &text(LABEL_PX - 1.0))?;
        let (pw, ph) = plot_px(panel);
        let (hu, hv) = (pw / scale / 2.0, ph / scale / 2.0);
        let (u0, u1) = pad_range(Some((centre[u] - hu, centre[u] + hu)), 0.0);
        let (v0, v1) = pad_range(Some((centre[v] - hv, centre[v] + hv)), 0.0);
        let fu = linear_formatter(u0, u1, 6);
        let fv = linear_formatter(v0, v1, 7);
        let mut chart = ChartBuilder::on(&chart_area)
            .margin(MARGIN)
            .x_label_area_size(X_AREA)
            .y_label_area_size(Y_AREA)
            .build_cartesian_2d(u0..u1, v0..v1)?;
        chart
            .configure_mesh()
            .x_labels(6)
            .y_labels(7)
            .x_label_formatter(&fu)
            .y_label_formatter(&fv)
            .bold_line_style(GRID_GREY)
            .light_line_style(RGBColor(246, 246, 246))
            .max_light_lines(1)
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX - 1.0))
            .x_desc(AXIS_NAMES[u])
            .y_desc(AXIS_NAMES[v])
            .draw()?;
        let proj = |p: &[f64; 3]| (p[u], p[v]);
        let ok = |s: &&[[f64; 3]; 2]| s.iter().flatten().all(|c| c.is_finite());
        // the undeformed members as bands of their section depth in this view
        let bands = m.undeformed.iter().enumerate().filter_map(|(k, s)| {
            let h = m.half_extents.get(k)?;
            let (a, b) = (proj(&s[0]), proj(&s[1]));
            let (du, dv) = (b.0 - a.0, b.1 - a.1);
            let len = du.hypot(dv);
            // seen end-on: the section itself
            let (nu, nv) = if len > 1e-12 {
                (-dv / len, du / len)
            } else {
                (1.0, 0.0)
            };
            let half = nu.abs() * h[u] + nv.abs() * h[v];
            if !(half > 0.0) || !s.iter().flatten().all(|c| c.is_finite()) {
                return None;
            }
            let (ou, ov) = (nu * half, nv * half);
            let pts = if len > 1e-12 {
                vec![
                    (a.0 + ou, a.1 + ov),
                    (b.0 + ou, b.1 + ov),
                    (b.0 - ou, b.1 - ov),
                    (a.0 - ou, a.1 - ov),
                ]
            } else {
                vec![
                    (a.0 - h[u], a.1 - h[v]),
                    (a.0 + h[u], a.1 - h[v]),
                    (a.0 + h[u], a.1 + h[v]),
                    (a.0 - h[u], a.1 + h[v]),
                ]
            };
            Some(Polygon::new(pts, SECTION.filled()))
        });
        chart.draw_series(bands)?;
        chart.draw_series(
            m.deformed.iter().filter(ok).map(|s| {
                PathElement::new(vec![proj(&s[0]), proj(&s[1])], DEFORMED.stroke_width(3))
            }),
        )?;
        // the undeformed axes on top, dashed-looking thin dark grey: visible where the mode
        // runs over them
        chart.draw_series(m.undeformed.iter().filter(ok).map(|s| {
            PathElement::new(
                vec![proj(&s[0]), proj(&s[1])],
                UNDEFORMED_AXIS.stroke_width(1),
            )
        }))?;
        chart.draw_series(
            m.points
                .iter()
                .filter(|p| p.iter().all(|c| c.is_finite()))
                .map(|p| Circle::new(proj(p), 4, POINT.filled())),
        )?;
        // Component names in the front view only (A, B and the platform stand at different
        // heights there); names at one projected point are merged ("link 1, link 3").
        if (u, v) == (0, 2) {
            let label_style = text(TICK_PX)
                .color(&LABEL)
                .pos(Pos::new(HPos::Left, VPos::Center));
            let tol = 2.0 / scale;
            let mut merged: Vec<((f64, f64), String)> = Vec::new();
            for (p, name) in m
                .labels
                .iter()
                .filter(|(p, _)| p.iter().all(|c| c.is_finite()))
            {
                let q = proj(p);
                match merged
                    .iter_mut()
                    .find(|(r, _)| (r.0 - q.0).abs() < tol && (r.1 - q.1).abs() < tol)
                {
                    Some((_, n)) => {
                        n.push_str(", ");
                        n.push_str(name);
                    }
                    None => merged.push((q, name.clone())),
                }
            }
            // the members as they are drawn: bands of their section depth, the mode's lines
            let mut members: Vec<((f64, f64), (f64, f64), f64)> = Vec::new();
            for (k, sg) in m.undeformed.iter().enumerate().filter(|(_, s)| ok(s)) {
                let h = m.half_extents.get(k).copied().unwrap_or([0.0; 3]);
                members.push((proj(&sg[0]), proj(&sg[1]), h[u].max(h[v])));
            }
            for sg in m.deformed.iter().filter(ok) {
                members.push((proj(&sg[0]), proj(&sg[1]), 1.5 / scale));
            }
            let boxes = place_labels(&merged, &members, (u0, u1, v0, v1), scale, TICK_PX);
            for ((q, name), b) in merged.into_iter().zip(boxes) {
                // a leader from the point to the nearest point of the text's box
                let near = (q.0.clamp(b.x, b.x + b.w), q.1.clamp(b.y - b.hh, b.y + b.hh));
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![q, near],
                    LABEL.stroke_width(1),
                )))?;
                chart.draw_series(std::iter::once(
                    EmptyElement::at(q) + Circle::new((0, 0), 3, LABEL.filled()),
                ))?;
                chart.draw_series(std::iter::once(Text::new(
                    name,
                    (b.x, b.y),
                    label_style.clone(),
                )))?;
            }
        }
        chart.draw_series(std::iter::once(Rectangle::new(
            [(u0, v0), (u1, v1)],
            BLACK.mix(0.6).stroke_width(1),
        )))?;
        if empty {
            draw_no_data(&chart.plotting_area().strip_coord_spec(), "no geometry")?;
        }
    }
    Ok(())
}

/// Legend strip: line samples for undeformed / deformed, dot for points.
fn paint_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, m: &ModeShape) -> Result<()> {
    let style = text(LEGEND_PX + 1.0).pos(Pos::new(HPos::Left, VPos::Center));
    let mut items: Vec<(u8, &str)> = vec![
        (0, "undeformed frame (members as deep as their sections)"),
        (
            1,
            "mode shape (the largest displacement drawn as the row title says)",
        ),
    ];
    if !m.points.is_empty() {
        items.push((2, "joints / body reference points"));
    }
    let items_w: Vec<i32> = items
        .iter()
        .map(|(_, s)| {
            area.estimate_text_size(s, &style)
                .map(|(w, _)| w as i32)
                .unwrap_or(0)
                + 40
        })
        .collect();
    let gap = 40;
    let total: i32 = items_w.iter().sum::<i32>() + gap * (items.len() as i32 - 1);
    let (w, h) = area.dim_in_pixel();
    let mut x = (w as i32 - total) / 2;
    let y = h as i32 / 2;
    for ((kind, s), iw) in items.iter().zip(items_w) {
        match kind {
            0 => {
                area.draw(&Rectangle::new(
                    [(x, y - 5), (x + 30, y + 5)],
                    SECTION.filled(),
                ))?;
                area.draw(&PathElement::new(
                    vec![(x, y), (x + 30, y)],
                    UNDEFORMED_AXIS.stroke_width(1),
                ))?
            }
            1 => area.draw(&PathElement::new(
                vec![(x, y), (x + 30, y)],
                DEFORMED.stroke_width(3),
            ))?,
            _ => area.draw(&Circle::new((x + 15, y), 4, POINT.filled()))?,
        }
        area.draw_text(s, &style, (x + 38, y))?;
        x += iw + gap;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{place_labels, LabelBox};

    /// Labels on a frame of crossing members (a ring with spokes and posts, the components'
    /// points on the members, two at one point's height) are placed clear of every member
    /// band, of one another and of the panel's edges; each stays near its point.
    #[test]
    fn labels_are_placed_clear_of_the_members() {
        let scale = 1700.0; // px per m
        let h = 0.006; // half depth of every band
        let mut members = Vec::new();
        // a ring of 12 chords of radius 0.08, spokes to the centre, two posts
        let p = |k: usize| {
            let a = std::f64::consts::TAU * k as f64 / 12.0;
            (0.08 * a.cos(), 0.08 * a.sin())
        };
        for k in 0..12 {
            members.push((p(k), p(k + 1), h));
            if k % 3 == 0 {
                members.push(((0.0, 0.0), p(k), h));
            }
        }
        members.push(((-0.03, -0.1), (-0.03, 0.1), h));
        members.push(((0.03, -0.1), (0.03, 0.1), h));
        let l = |x: f64, y: f64, n: &str| ((x, y), n.to_string());
        let labels = [
            l(0.0, 0.0, "component A"),
            l(0.08, 0.0, "B (ring)"),
            l(-0.03, 0.058, "link 1, link 3"),
            l(0.03, 0.058, "link 4"),
            l(0.0, 0.08, "platform (tool)"),
        ];
        let bounds = (-0.15, 0.15, -0.13, 0.13);
        let boxes = place_labels(&labels, &members, bounds, scale, 14.0);
        let pad = 3.0 / scale;
        for (b, ((x, y), name)) in boxes.iter().zip(&labels) {
            for &(a, c, half) in &members {
                let d = b.segment_distance(a, c);
                assert!(d >= half + pad - 1e-12, "{name}: {d} from a member");
            }
            assert!(b.x >= bounds.0 && b.x + b.w <= bounds.1, "{name}");
            assert!(b.y - b.hh >= bounds.2 && b.y + b.hh <= bounds.3, "{name}");
            let near = (x.clamp(b.x, b.x + b.w) - x).hypot(y.clamp(b.y - b.hh, b.y + b.hh) - y);
            assert!(near * scale <= 160.0, "{name}: {} px away", near * scale);
        }
        for i in 0..boxes.len() {
            for j in 0..i {
                assert!(!boxes[i].overlaps(&boxes[j], 0.0), "{i} and {j} overlap");
            }
        }
    }

    /// The box-to-segment distance: a segment through the box is at 0, one beside it at the
    /// gap, one past a corner at the corner's distance (closed forms).
    #[test]
    fn box_to_segment_distance_closed_forms() {
        let b = LabelBox {
            x: 0.0,
            y: 0.0,
            w: 2.0,
            hh: 0.5,
        };
        assert_eq!(b.segment_distance((-1.0, 0.0), (3.0, 0.0)), 0.0);
        assert!((b.segment_distance((0.0, 1.5), (2.0, 1.5)) - 1.0).abs() < 1e-12);
        assert!((b.segment_distance((3.0, 1.5), (3.0, 4.0)) - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(b.segment_distance((1.0, -3.0), (1.0, 3.0)), 0.0);
    }
}

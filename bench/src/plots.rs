//! Hand-written SVG: grouped bar charts with 95% intervals, stacked bars, and top-down
//! trajectory maps. Pure functions of their inputs (numbers printed with fixed decimals), so a
//! plot is byte-identical whenever its data is.

use std::fmt::Write;

use glam::Vec2;
use ieve_scenes::Annotation;

use crate::stats::Estimate;

/// Colours of series, in order (Okabe–Ito, then greys).
pub const PALETTE: [&str; 10] = [
    "#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000",
    "#777777", "#BBBBBB",
];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Grouped vertical bars on a 0–1 axis: one group per category, one bar per series, each with
/// its interval as a whisker; an empty cell (`None` or n = 0) draws no bar.
pub fn grouped_bars(
    title: &str,
    y_label: &str,
    categories: &[String],
    series: &[(String, Vec<Option<Estimate>>)],
) -> String {
    let (left, right, top, bottom) = (60.0, 20.0, 40.0, 90.0);
    let group_w = (series.len().max(1) as f64 * 14.0 + 16.0).max(50.0);
    let plot_w = group_w * categories.len().max(1) as f64;
    let plot_h = 220.0;
    let legend_h = 16.0 * series.len() as f64;
    let (w, h) = (left + plot_w + right, top + plot_h + bottom + legend_h);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="11">"#
    );
    let _ = write!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = write!(
        s,
        r#"<text x="{left}" y="20" font-size="14" font-weight="bold">{}</text>"#,
        esc(title)
    );
    let y = |v: f64| top + plot_h * (1.0 - v.clamp(0.0, 1.0));
    for k in 0..=4 {
        let v = k as f64 / 4.0;
        let _ = write!(
            s,
            r##"<line x1="{left}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{v:.2}</text>"##,
            left + plot_w,
            y(v),
            y(v),
            left - 4.0,
            y(v) + 4.0
        );
    }
    let _ = write!(
        s,
        r#"<text transform="translate(14 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        top + plot_h / 2.0,
        esc(y_label)
    );
    for (ci, cat) in categories.iter().enumerate() {
        let gx = left + ci as f64 * group_w;
        for (si, (_, values)) in series.iter().enumerate() {
            let Some(Some(e)) = values.get(ci) else {
                continue;
            };
            if e.n == 0 {
                continue;
            }
            let x = gx + 8.0 + si as f64 * 14.0;
            let colour = PALETTE[si % PALETTE.len()];
            let _ = write!(
                s,
                r#"<rect x="{x:.1}" y="{:.1}" width="12" height="{:.1}" fill="{colour}"><title>{:.3} (n = {})</title></rect>"#,
                y(e.value),
                (y(0.0) - y(e.value)).max(0.0),
                e.value,
                e.n
            );
            if let Some([lo, hi]) = e.ci95 {
                let cx = x + 6.0;
                let _ = write!(
                    s,
                    r#"<line x1="{cx:.1}" x2="{cx:.1}" y1="{:.1}" y2="{:.1}" stroke="black"/><line x1="{:.1}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="black"/><line x1="{:.1}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="black"/>"#,
                    y(lo),
                    y(hi),
                    cx - 3.0,
                    cx + 3.0,
                    y(lo),
                    y(lo),
                    cx - 3.0,
                    cx + 3.0,
                    y(hi),
                    y(hi)
                );
            }
        }
        let _ = write!(
            s,
            r#"<text transform="translate({:.1} {:.1}) rotate(35)">{}</text>"#,
            gx + group_w / 2.0 - 6.0,
            top + plot_h + 14.0,
            esc(cat)
        );
    }
    let _ = write!(
        s,
        r#"<line x1="{left}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="black"/>"#,
        left + plot_w,
        y(0.0),
        y(0.0)
    );
    legend(
        &mut s,
        series.iter().map(|(n, _)| n.as_str()),
        left,
        top + plot_h + bottom - 10.0,
    );
    s.push_str("</svg>\n");
    s
}

fn legend<'a>(s: &mut String, names: impl Iterator<Item = &'a str>, x: f64, y0: f64) {
    for (i, name) in names.enumerate() {
        let y = y0 + i as f64 * 16.0;
        let _ = write!(
            s,
            r#"<rect x="{x:.1}" y="{:.1}" width="10" height="10" fill="{}"/><text x="{:.1}" y="{:.1}">{}</text>"#,
            y - 9.0,
            PALETTE[i % PALETTE.len()],
            x + 14.0,
            y,
            esc(name)
        );
    }
}

/// Horizontal stacked bars: one row per item, one segment per part (`values` in the parts'
/// order, any non-negative unit), scaled to the largest row; `unit` labels the row totals.
pub fn stacked_bars(
    title: &str,
    parts: &[&str],
    rows: &[(String, Vec<f64>)],
    unit: &str,
) -> String {
    let (left, right, top) = (200.0, 90.0, 40.0);
    let plot_w = 420.0;
    let row_h = 22.0;
    let h = top + rows.len() as f64 * row_h + 20.0 + parts.len() as f64 * 16.0 + 10.0;
    let w = left + plot_w + right;
    let max = rows
        .iter()
        .map(|(_, v)| v.iter().sum::<f64>())
        .fold(0.0f64, f64::max)
        .max(1e-12);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="11">"#
    );
    let _ = write!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = write!(
        s,
        r#"<text x="10" y="20" font-size="14" font-weight="bold">{}</text>"#,
        esc(title)
    );
    for (ri, (name, values)) in rows.iter().enumerate() {
        let y = top + ri as f64 * row_h;
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            left - 6.0,
            y + 14.0,
            esc(name)
        );
        let mut x = left;
        for (pi, v) in values.iter().enumerate() {
            let bw = plot_w * v.max(0.0) / max;
            let _ = write!(
                s,
                r#"<rect x="{x:.1}" y="{:.1}" width="{bw:.1}" height="16" fill="{}"><title>{}: {v:.3} {}</title></rect>"#,
                y + 2.0,
                PALETTE[pi % PALETTE.len()],
                esc(parts.get(pi).copied().unwrap_or("?")),
                esc(unit)
            );
            x += bw;
        }
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}">{:.3} {}</text>"#,
            x + 4.0,
            y + 14.0,
            values.iter().sum::<f64>(),
            esc(unit)
        );
    }
    legend(
        &mut s,
        parts.iter().copied(),
        left,
        top + rows.len() as f64 * row_h + 24.0,
    );
    s.push_str("</svg>\n");
    s
}

/// What a trajectory map shows besides the house.
pub struct TrajectoryMap<'a> {
    pub title: &'a str,
    /// Goal instance id, highlighted (others of its category drawn as look-alikes).
    pub goal_object_id: u32,
    /// The goal's view points, top-down `[x, z]`, metres.
    pub view_points_xz_m: &'a [[f32; 2]],
    pub trajectory_xz_m: &'a [[f32; 2]],
    pub success: bool,
}

/// A top-down map (+x to the right, +z down the page): rooms, instances (the goal filled red,
/// its look-alikes outlined orange), the goal's view points, the path (start ○, end ×).
#[expect(
    clippy::too_many_lines,
    reason = "one SVG drawn layer by layer (rooms, instances, view points, path), each a few lines"
)]
pub fn trajectory_map(annotation: Option<&Annotation>, m: &TrajectoryMap) -> String {
    // Bounds over everything drawn.
    let mut pts: Vec<Vec2> = m
        .trajectory_xz_m
        .iter()
        .chain(m.view_points_xz_m)
        .map(|p| Vec2::new(p[0], p[1]))
        .collect();
    if let Some(a) = annotation {
        for r in &a.rooms {
            pts.extend(r.polygon.iter().copied());
        }
    }
    if pts.is_empty() {
        pts.push(Vec2::ZERO);
    }
    let lo = pts
        .iter()
        .fold(Vec2::splat(f32::INFINITY), |a, p| a.min(*p))
        - 0.5;
    let hi = pts
        .iter()
        .fold(Vec2::splat(f32::NEG_INFINITY), |a, p| a.max(*p))
        + 0.5;
    let size = (hi - lo).max(Vec2::splat(1.0));
    let scale = 360.0 / size.x.max(size.y);
    let (w, h) = (size.x * scale, size.y * scale + 30.0);
    let px = |p: Vec2| ((p.x - lo.x) * scale, (p.y - lo.y) * scale + 30.0);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif" font-size="11">"#
    );
    let _ = write!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = write!(
        s,
        r#"<text x="4" y="14" font-size="12" font-weight="bold">{}</text><text x="4" y="26" fill="{}">{}</text>"#,
        esc(m.title),
        if m.success { "#009E73" } else { "#D55E00" },
        if m.success { "success" } else { "failure" }
    );
    if let Some(a) = annotation {
        for r in &a.rooms {
            let d: Vec<String> = r
                .polygon
                .iter()
                .map(|p| {
                    let (x, y) = px(*p);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = write!(
                s,
                r##"<polygon points="{}" fill="#f4f4f4" stroke="#999"/>"##,
                d.join(" ")
            );
        }
        let goal_category = a.instance(m.goal_object_id).and_then(|i| i.category);
        for inst in &a.instances {
            let is_goal = inst.id == m.goal_object_id;
            let look_alike = !is_goal && goal_category.is_some() && inst.category == goal_category;
            let (fill, stroke) = match (is_goal, look_alike, inst.category.is_some()) {
                (true, _, _) => ("#D55E00", "#D55E00"),
                (_, true, _) => ("none", "#E69F00"),
                (_, _, true) => ("#e0e0e0", "#bbb"),
                _ => ("#eaeaea", "none"),
            };
            let c = inst.obb.corners();
            // The footprint: the box's bottom face, corners 0..4 in the obb's order.
            let mut foot: Vec<Vec2> = c.iter().map(|p| Vec2::new(p.x, p.z)).collect();
            foot.truncate(8);
            let hull = convex_hull(&foot);
            let d: Vec<String> = hull
                .iter()
                .map(|p| {
                    let (x, y) = px(*p);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = write!(
                s,
                r#"<polygon points="{}" fill="{fill}" stroke="{stroke}" stroke-width="1.5"/>"#,
                d.join(" ")
            );
        }
    }
    for p in m.view_points_xz_m {
        let (x, y) = px(Vec2::new(p[0], p[1]));
        let _ = write!(
            s,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="1.2" fill="#009E73"/>"##
        );
    }
    if !m.trajectory_xz_m.is_empty() {
        let d: Vec<String> = m
            .trajectory_xz_m
            .iter()
            .map(|p| {
                let (x, y) = px(Vec2::new(p[0], p[1]));
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = write!(
            s,
            r##"<polyline points="{}" fill="none" stroke="#0072B2" stroke-width="1.5"/>"##,
            d.join(" ")
        );
        let first = m.trajectory_xz_m[0];
        let (x, y) = px(Vec2::new(first[0], first[1]));
        let _ = write!(
            s,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="4" fill="none" stroke="#0072B2" stroke-width="2"/>"##
        );
        let last = m.trajectory_xz_m[m.trajectory_xz_m.len() - 1];
        let (x, y) = px(Vec2::new(last[0], last[1]));
        let _ = write!(
            s,
            r##"<path d="M{:.1},{:.1}L{:.1},{:.1}M{:.1},{:.1}L{:.1},{:.1}" stroke="#000" stroke-width="2"/>"##,
            x - 4.0,
            y - 4.0,
            x + 4.0,
            y + 4.0,
            x - 4.0,
            y + 4.0,
            x + 4.0,
            y - 4.0
        );
    }
    s.push_str("</svg>\n");
    s
}

/// Convex hull (monotone chain), counter-clockwise.
fn convex_hull(points: &[Vec2]) -> Vec<Vec2> {
    let mut p: Vec<Vec2> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp_dot(b - o);
    let mut lower: Vec<Vec2> = Vec::new();
    for &q in &p {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0.0 {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<Vec2> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0.0 {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::wilson;

    #[test]
    fn bar_chart_draws_a_bar_and_whisker_per_cell() {
        let svg = grouped_bars(
            "t",
            "Success",
            &["a".into(), "b".into()],
            &[
                ("x".into(), vec![Some(wilson(3, 4)), None]),
                ("y".into(), vec![Some(wilson(1, 4)), Some(wilson(0, 0))]),
            ],
        );
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        // Two drawn bars (plus legend swatches and the background), two whiskers.
        assert_eq!(svg.matches("<title>").count(), 2);
        assert!(svg.contains("0.750 (n = 4)"));
    }

    #[test]
    fn hull_of_a_box_footprint_is_four_corners() {
        let pts = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
            Vec2::new(0.5, 0.5),
            Vec2::new(0.0, 0.0),
        ];
        assert_eq!(convex_hull(&pts).len(), 4);
    }
}

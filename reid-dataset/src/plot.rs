//! The paper's Fig. 6 as an SVG: TP, TN, FN and FP rates against the match-count threshold, one
//! panel per level, with the released thresholds (60, 100; dashed) and the fitted one (solid).

// Each SVG element is written as one line ending in a newline.
#![expect(
    clippy::write_with_newline,
    reason = "SVG elements written one a line, each `write!` ending in its own newline"
)]

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::calibrate::Samples;
use crate::spec::{Level, LevelBand};

const PANEL_W: f32 = 300.0;
const PANEL_H: f32 = 220.0;
const MARGIN: f32 = 46.0;

/// An SVG with one panel per band's level; `fitted` marks a threshold per level.
#[expect(clippy::too_many_lines, reason = "one SVG drawn panel by panel")]
pub fn fig6_svg(
    title: &str,
    samples: &BTreeMap<Option<Level>, Samples>,
    levels: &[LevelBand],
    max_threshold: u32,
    fitted: &[(Level, u32)],
) -> String {
    let max_t = max_threshold.max(1) as f32;
    let width = levels.len() as f32 * (PANEL_W + MARGIN) + MARGIN;
    let height = PANEL_H + 2.5 * MARGIN + 24.0;
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="11">
<rect width="100%" height="100%" fill="white"/>
<text x="{}" y="18" text-anchor="middle" font-size="14">{}</text>
"#,
        width / 2.0,
        escape(title)
    );
    let curves: [(&str, &str); 4] = [
        ("TP", "#2a9d3c"),
        ("TN", "#1f5fbf"),
        ("FN", "#e08a1e"),
        ("FP", "#cc2a2a"),
    ];
    for (i, band) in levels.iter().enumerate() {
        let x0 = MARGIN + i as f32 * (PANEL_W + MARGIN);
        let y0 = MARGIN;
        let px = |t: f32| x0 + t / max_t * PANEL_W;
        let py = |r: f32| y0 + (1.0 - r) * PANEL_H;
        let smp = samples.get(&Some(band.level)).cloned().unwrap_or_default();
        let _ = write!(
            s,
            r##"<rect x="{x0}" y="{y0}" width="{PANEL_W}" height="{PANEL_H}" fill="none" stroke="#444"/>
<text x="{}" y="{}" text-anchor="middle">{} [{}, {}) m — {} pos, {} neg</text>
"##,
            x0 + PANEL_W / 2.0,
            y0 - 6.0,
            band.level,
            band.min_m,
            band.max_m,
            smp.positive.len(),
            smp.negative.len()
        );
        for k in 0..=5 {
            let r = k as f32 / 5.0;
            let y = py(r);
            let _ = write!(
                s,
                r##"<line x1="{x0}" x2="{}" y1="{y}" y2="{y}" stroke="#ddd"/><text x="{}" y="{}" text-anchor="end">{r:.1}</text>
"##,
                x0 + PANEL_W,
                x0 - 4.0,
                y + 4.0,
            );
        }
        let step = (max_threshold / 6).max(1);
        let mut t = 0;
        while t <= max_threshold {
            let _ = write!(
                s,
                r#"<text x="{}" y="{}" text-anchor="middle">{t}</text>
"#,
                px(t as f32),
                y0 + PANEL_H + 14.0
            );
            t += step;
        }
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">match-count threshold</text>
"#,
            x0 + PANEL_W / 2.0,
            y0 + PANEL_H + 30.0
        );
        for (t, dash) in [(60.0, "4,3"), (100.0, "4,3")] {
            let _ = write!(
                s,
                r##"<line x1="{x}" x2="{x}" y1="{y0}" y2="{}" stroke="#888" stroke-dasharray="{dash}"/>
"##,
                y0 + PANEL_H,
                x = px(t)
            );
        }
        if let Some((_, t)) = fitted.iter().find(|(l, _)| *l == band.level) {
            let x = px(*t as f32);
            let _ = write!(
                s,
                r##"<line x1="{x}" x2="{x}" y1="{y0}" y2="{}" stroke="#000" stroke-width="1.5"/><text x="{}" y="{}">fit {t}</text>
"##,
                y0 + PANEL_H,
                x + 3.0,
                y0 + 12.0,
            );
        }
        if smp.positive.is_empty() && smp.negative.is_empty() {
            continue;
        }
        for (ci, (name, colour)) in curves.iter().enumerate() {
            let mut pts = String::new();
            for t in 0..=max_threshold {
                let r = smp.rates(t as f32);
                let v = [r.tp, r.tn, r.fn_, r.fp][ci];
                if v.is_nan() {
                    continue;
                }
                let _ = write!(pts, "{:.1},{:.1} ", px(t as f32), py(v));
            }
            let _ = write!(
                s,
                r#"<polyline fill="none" stroke="{colour}" stroke-width="1.6" points="{pts}"/>
"#
            );
            if i == 0 {
                let ly = y0 + PANEL_H + 48.0;
                let lx = x0 + ci as f32 * 60.0;
                let _ = write!(
                    s,
                    r#"<line x1="{lx}" x2="{}" y1="{ly}" y2="{ly}" stroke="{colour}" stroke-width="3"/><text x="{}" y="{}">{name}</text>
"#,
                    lx + 18.0,
                    lx + 22.0,
                    ly + 4.0
                );
            }
        }
    }
    s += "</svg>\n";
    s
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

//! A top-down picture of an episode's map: unexplored grey, explored white, obstacles dark,
//! category cells in their colour, rejected candidates red, the confirmed goal green, collision
//! cells orange, the trajectory blue, and (when the caller knows it) the true goal as a magenta
//! cross. Image up = start frame +X (forward), image right = start frame −Y (right).

use ieve_scenes::Category;
use image::{Rgb, RgbImage};

use crate::agent::EpisodeReport;
use crate::mapping::SemanticMap;
use crate::planner::Window;

fn category_colour(c: Category) -> [u8; 3] {
    match c {
        Category::Chair => [230, 160, 40],
        Category::Couch => [150, 90, 200],
        Category::Plant => [60, 170, 60],
        Category::Bed => [90, 140, 220],
        Category::Toilet => [40, 190, 190],
        Category::Tv => [200, 60, 140],
    }
}

/// Renders `map` (its touched box plus a margin) at `px_per_cell` pixels per cell.
pub fn render_map(
    map: &SemanticMap,
    report: &EpisodeReport,
    confirmed: Option<&[u32]>,
    rejected: Option<&[bool]>,
    true_goal_xy_m: Option<(f32, f32)>,
    px_per_cell: u32,
) -> RgbImage {
    let win = Window::around(map, &[], 10);
    let s = px_per_cell.max(1);
    // Image column from −Y, row from −X: map cell (x, y) → (col = (y1 - y), row = (x1 - x)).
    let (w, h) = (win.h as u32 * s, win.w as u32 * s);
    let mut img = RgbImage::from_pixel(w, h, Rgb([200, 200, 200]));
    let size = map.size;
    let put = |x: usize, y: usize, c: [u8; 3], img: &mut RgbImage| {
        if x < win.x0 || y < win.y0 || x >= win.x0 + win.w || y >= win.y0 + win.h {
            return;
        }
        let col = (win.y0 + win.h - 1 - y) as u32 * s;
        let row = (win.x0 + win.w - 1 - x) as u32 * s;
        for dy in 0..s {
            for dx in 0..s {
                img.put_pixel(col + dx, row + dy, Rgb(c));
            }
        }
    };
    for l in 0..win.len() {
        let k = win.global(size, l);
        let (x, y) = (k % size, k / size);
        let mut c = if map.explored[k] > 0.0 {
            [255, 255, 255]
        } else {
            [200, 200, 200]
        };
        if map.obstacle[k] > 0.0 {
            c = [70, 70, 70];
        }
        for (ci, cat) in Category::ALL.iter().enumerate() {
            if map.category[ci][k] > 0.0 {
                c = category_colour(*cat);
            }
        }
        if rejected.is_some_and(|r| r[k]) && map.obstacle[k] > 0.0 {
            c = [220, 40, 40];
        }
        if map.collision[k] {
            c = [255, 140, 0];
        }
        if map.visited[k] {
            c = [40, 80, 230];
        }
        put(x, y, c, &mut img);
    }
    for &k in confirmed.unwrap_or(&[]) {
        let k = k as usize;
        put(k % size, k / size, [0, 200, 0], &mut img);
    }
    if let Some(last) = report.trace.last()
        && let Some((x, y)) = map.cell_of(last.x_m, last.y_m)
    {
        for d in -2i64..=2 {
            for e in -2i64..=2 {
                put(
                    (x as i64 + d) as usize,
                    (y as i64 + e) as usize,
                    [255, 120, 0],
                    &mut img,
                );
            }
        }
    }
    if let Some((gx, gy)) = true_goal_xy_m
        && let Some((x, y)) = map.cell_of(gx, gy)
    {
        for d in -4i64..=4 {
            put(
                (x as i64 + d) as usize,
                (y as i64 + d) as usize,
                [255, 0, 255],
                &mut img,
            );
            put(
                (x as i64 + d) as usize,
                (y as i64 - d) as usize,
                [255, 0, 255],
                &mut img,
            );
        }
    }
    img
}

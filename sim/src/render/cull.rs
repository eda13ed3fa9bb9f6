//! Which cells (rooms) to draw: per-cell frustum culling plus portal culling through doorways.
//!
//! Both are exact in effect: a cell is skipped only when none of its triangles can cover a pixel
//! centre that is not already covered by something nearer, under the scene's promise that a
//! camera inside a cell's `interior` sees other cells only through portal `opening` boxes.

use glam::{Mat4, Vec2, Vec3, Vec4};
use ieve_scenes::{Aabb, Cell, Portal};

use super::camera::NEAR_M;

/// A screen rectangle in normalised device coordinates (x right, y up, [-1, 1]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rect {
    pub(crate) min: Vec2,
    pub(crate) max: Vec2,
}

impl Rect {
    pub(crate) const FULL: Rect = Rect {
        min: Vec2::splat(-1.0),
        max: Vec2::splat(1.0),
    };

    fn intersect(&self, other: &Rect) -> Option<Rect> {
        let r = Rect {
            min: self.min.max(other.min),
            max: self.max.min(other.max),
        };
        (r.min.x <= r.max.x && r.min.y <= r.max.y).then_some(r)
    }

    fn union(&self, other: &Rect) -> Rect {
        Rect {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    fn contains(&self, other: &Rect) -> bool {
        self.min.cmple(other.min).all() && self.max.cmpge(other.max).all()
    }
}

/// Where a box lands on screen.
enum Projection {
    /// Entirely behind the camera: no ray from the camera meets it.
    Behind,
    /// Some corner lies closer than the near plane: no useful bound, keep the current rect.
    Straddles,
    /// All corners in front: the box's projection lies inside this rect.
    Rect(Rect),
}

/// The portal graph of a scene, built once at upload.
#[derive(Clone, Debug, Default)]
pub(crate) struct CullGraph {
    cells: Vec<CellInfo>,
    portals: Vec<Aabb>,
    /// Per cell: (portal index, neighbour cell).
    neighbours: Vec<Vec<(u32, u32)>>,
}

#[derive(Clone, Debug)]
struct CellInfo {
    bounds: Aabb,
    interior: Option<Aabb>,
}

impl CullGraph {
    /// Builds the graph; portals must name existing cells (checked by the caller).
    pub(crate) fn new(cells: &[Cell], portals: &[Portal]) -> Self {
        let mut neighbours = vec![Vec::new(); cells.len()];
        for (p, portal) in portals.iter().enumerate() {
            let [a, b] = portal.cells;
            if a == b {
                continue;
            }
            neighbours[a as usize].push((p as u32, b));
            neighbours[b as usize].push((p as u32, a));
        }
        CullGraph {
            cells: cells
                .iter()
                .map(|c| CellInfo {
                    bounds: c.bounds,
                    interior: c.interior,
                })
                .collect(),
            portals: portals.iter().map(|p| p.opening).collect(),
            neighbours,
        }
    }

    /// Frustum test only: whether each cell's bounds meet the view frustum (full screen).
    pub(crate) fn frustum_only(&self, clip_from_world: Mat4) -> Vec<Option<Rect>> {
        let planes = frustum_planes(clip_from_world);
        self.cells
            .iter()
            .map(|c| box_in_frustum(&c.bounds, &planes).then_some(Rect::FULL))
            .collect()
    }

    /// Cells to draw for a camera at `camera_pos_world` with `clip_from_world`, each with the
    /// screen rect its geometry can be seen in (the whole screen for the camera's own cells and
    /// cells without interior); `None` = skip. `pixel_ndc` is the size of one pixel in NDC
    /// (2/W, 2/H), used as a safety margin on portal rects.
    pub(crate) fn visible(
        &self,
        clip_from_world: Mat4,
        camera_pos_world: Vec3,
        pixel_ndc: Vec2,
    ) -> Vec<Option<Rect>> {
        let planes = frustum_planes(clip_from_world);
        let n = self.cells.len();
        let start: Vec<usize> = (0..n)
            .filter(|&c| {
                self.cells[c]
                    .interior
                    .is_some_and(|i| i.contains(camera_pos_world))
            })
            .collect();
        if start.is_empty() || self.portals.is_empty() {
            return self.frustum_only(clip_from_world);
        }

        let margin = pixel_ndc * 2.0 + Vec2::splat(1e-4);
        let mut rects: Vec<Option<Rect>> = vec![None; n];
        let mut queue: Vec<usize> = Vec::with_capacity(n);
        for &s in &start {
            rects[s] = Some(Rect::FULL);
            queue.push(s);
        }
        // Rects only grow, so this terminates; the cap is a guard against float ping-pong.
        let mut budget = 64 * (self.portals.len() + n) + 64;
        while let Some(c) = queue.pop() {
            if budget == 0 {
                return self.frustum_only(clip_from_world);
            }
            budget -= 1;
            let Some(rect) = rects[c] else { continue };
            for &(p, other) in &self.neighbours[c] {
                let narrowed = match project_box(&self.portals[p as usize], clip_from_world) {
                    Projection::Behind => continue,
                    Projection::Straddles => rect,
                    Projection::Rect(r) => {
                        let r = Rect {
                            min: r.min - margin,
                            max: r.max + margin,
                        };
                        match rect.intersect(&r) {
                            Some(r) => r,
                            None => continue,
                        }
                    }
                };
                let other = other as usize;
                match rects[other] {
                    Some(old) if old.contains(&narrowed) => {}
                    Some(old) => {
                        rects[other] = Some(old.union(&narrowed));
                        queue.push(other);
                    }
                    None => {
                        rects[other] = Some(narrowed);
                        queue.push(other);
                    }
                }
            }
        }

        self.cells
            .iter()
            .zip(&rects)
            .map(|(cell, rect)| {
                if !box_in_frustum(&cell.bounds, &planes) {
                    return None;
                }
                if cell.interior.is_none() {
                    return Some(Rect::FULL);
                }
                let rect = (*rect)?;
                match project_box(&cell.bounds, clip_from_world) {
                    Projection::Behind => None,
                    Projection::Straddles => Some(rect),
                    Projection::Rect(r) => rect.intersect(&Rect {
                        min: r.min - margin,
                        max: r.max + margin,
                    }),
                }
            })
            .collect()
    }
}

/// The six planes (a, b, c, d) with a·x + b·y + c·z + d ≥ 0 inside, for depth in [0, 1].
fn frustum_planes(m: Mat4) -> [Vec4; 6] {
    let (r0, r1, r2, r3) = (m.row(0), m.row(1), m.row(2), m.row(3));
    [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2]
}

fn box_in_frustum(b: &Aabb, planes: &[Vec4; 6]) -> bool {
    if b.is_empty() {
        return false;
    }
    planes.iter().all(|p| {
        let n = p.truncate();
        let far_corner = Vec3::select(n.cmpge(Vec3::ZERO), b.max, b.min);
        // Slack of ~0.1 mm keeps the test conservative against rounding.
        n.dot(far_corner) + p.w >= -1e-4 * n.length()
    })
}

fn project_box(b: &Aabb, clip_from_world: Mat4) -> Projection {
    let mut min = Vec2::splat(f32::INFINITY);
    let mut max = Vec2::splat(f32::NEG_INFINITY);
    let mut all_behind = true;
    let mut straddles = false;
    for corner in b.corners() {
        let c = clip_from_world * corner.extend(1.0);
        // With our projection, w is the corner's depth along the optical axis.
        if c.w >= -1e-5 {
            all_behind = false;
        }
        if c.w < NEAR_M * 0.99 {
            straddles = true;
            continue;
        }
        let ndc = c.truncate().truncate() / c.w;
        min = min.min(ndc);
        max = max.max(ndc);
    }
    if all_behind {
        Projection::Behind
    } else if straddles {
        Projection::Straddles
    } else {
        Projection::Rect(Rect { min, max })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::{CameraSpec, camera_pose};

    fn aabb(min: [f32; 3], max: [f32; 3]) -> Aabb {
        Aabb {
            min: Vec3::from(min),
            max: Vec3::from(max),
        }
    }

    fn cell(bounds: Aabb, interior: Option<Aabb>) -> Cell {
        Cell {
            name: String::new(),
            indices: 0..0,
            bounds,
            interior,
        }
    }

    /// Three rooms in a row along -z, doors in the walls at z = -4 and z = -8, x in [-0.5, 0.5].
    fn corridor() -> CullGraph {
        let room = |z0: f32| {
            cell(
                aabb([-2.0, 0.0, z0 - 4.0], [2.0, 2.5, z0]),
                Some(aabb([-2.0, 0.0, z0 - 4.0], [2.0, 2.5, z0])),
            )
        };
        let cells = vec![room(0.0), room(-4.0), room(-8.0)];
        let door = |z: f32| aabb([-0.5, 0.0, z - 0.05], [0.5, 2.0, z + 0.05]);
        let portals = vec![
            Portal {
                cells: [0, 1],
                opening: door(-4.0),
            },
            Portal {
                cells: [1, 2],
                opening: door(-8.0),
            },
        ];
        CullGraph::new(&cells, &portals)
    }

    fn vis(g: &CullGraph, pos: Vec3, yaw: f32) -> Vec<bool> {
        let cam = CameraSpec::agent();
        let clip = cam.clip_from_camera() * camera_pose(pos, yaw, 0.0).inverse();
        g.visible(clip, pos, Vec2::new(2.0 / 480.0, 2.0 / 640.0))
            .iter()
            .map(Option::is_some)
            .collect()
    }

    #[test]
    fn sees_down_the_corridor_through_doors() {
        let g = corridor();
        assert_eq!(vis(&g, Vec3::new(0.0, 1.3, -1.0), 0.0), [true, true, true]);
    }

    #[test]
    fn door_out_of_view_hides_the_next_room() {
        let g = corridor();
        // Looking back (+z) from room 0: the door to room 1 is behind the camera.
        let v = vis(&g, Vec3::new(0.0, 1.3, -1.0), std::f32::consts::PI);
        assert_eq!(v, [true, false, false]);
        // Standing close to the wall beside the door and looking at the wall: the door is out
        // of view, so rooms 1 and 2 are skipped although their boxes are in the frustum.
        let pos = Vec3::new(1.5, 1.3, -3.0);
        assert_eq!(vis(&g, pos, 0.0), [true, false, false]);
        let clip = CameraSpec::agent().clip_from_camera() * camera_pose(pos, 0.0, 0.0).inverse();
        assert!(g.frustum_only(clip).iter().all(Option::is_some));
    }

    #[test]
    fn rooms_seen_through_a_door_get_the_door_rect() {
        let g = corridor();
        let cam = CameraSpec::agent();
        let pos = Vec3::new(0.0, 1.3, -1.0);
        let clip = cam.clip_from_camera() * camera_pose(pos, 0.0, 0.0).inverse();
        let rects = g.visible(clip, pos, Vec2::new(2.0 / 480.0, 2.0 / 640.0));
        assert_eq!(rects[0], Some(Rect::FULL));
        let door = rects[1].expect("room 1 visible");
        // The door (1 m wide, 3 m ahead) spans x in NDC about ±(0.5/3)/tan(21°) = ±0.43.
        assert!(door.min.x > -0.5 && door.max.x < 0.5, "{door:?}");
        assert!(door.max.y < 1.0 && door.min.y > -1.0, "{door:?}");
        // Room 2 is seen through both doors: its rect lies within room 1's.
        let far = rects[2].expect("room 2 visible");
        assert!(door.contains(&far), "{far:?} not inside {door:?}");
    }

    #[test]
    fn outside_every_room_falls_back_to_the_frustum() {
        let g = corridor();
        let v = vis(&g, Vec3::new(0.0, 1.3, 5.0), 0.0);
        assert_eq!(v, [true, true, true]);
        let v = vis(&g, Vec3::new(0.0, 1.3, 5.0), std::f32::consts::PI);
        assert_eq!(v, [false, false, false]);
    }
}

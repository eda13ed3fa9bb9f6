//! Primitive builders that append to a [`Mesh`], plus whole-mesh helpers.
//!
//! Conventions: metres, +y up, front faces wind counter-clockwise seen from outside, normals are
//! unit length and point outward. Texture coordinates are **metres of surface**: on a planar face
//! `u` runs along the face's "right" edge and `v` runs *down* the face (images are stored top row
//! first), so on vertical faces `v = -y`. On curved surfaces `u` is the arc length around the axis
//! and `v` the length along the profile. Dividing the UVs by a texture's physical repeat size
//! (see [`crate::texture::TextureSpec::repeat_m`]) gives final texture coordinates.

use glam::{Mat3, Mat4, Vec2, Vec3};

use crate::Mesh;

/// Which faces of a box to emit (a small bit set).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct BoxFaces(pub u8);

impl BoxFaces {
    /// The +x face.
    pub const POS_X: BoxFaces = BoxFaces(1);
    /// The -x face.
    pub const NEG_X: BoxFaces = BoxFaces(2);
    /// The top (+y) face.
    pub const TOP: BoxFaces = BoxFaces(4);
    /// The bottom (-y) face.
    pub const BOTTOM: BoxFaces = BoxFaces(8);
    /// The front (+z) face.
    pub const FRONT: BoxFaces = BoxFaces(16);
    /// The back (-z) face.
    pub const BACK: BoxFaces = BoxFaces(32);
    /// All six faces.
    pub const ALL: BoxFaces = BoxFaces(63);
    /// All faces but the bottom (for boxes standing on something).
    pub const NO_BOTTOM: BoxFaces = BoxFaces(63 & !8);

    /// Whether every face of `other` is in `self`.
    pub fn contains(self, other: BoxFaces) -> bool {
        self.0 & other.0 == other.0
    }

    /// `self` without the faces of `other`.
    pub fn without(self, other: BoxFaces) -> BoxFaces {
        BoxFaces(self.0 & !other.0)
    }

    /// Number of faces in the set.
    pub fn count(self) -> u32 {
        (self.0 & 63).count_ones()
    }
}

impl std::ops::BitOr for BoxFaces {
    type Output = BoxFaces;
    fn bitor(self, rhs: BoxFaces) -> BoxFaces {
        BoxFaces(self.0 | rhs.0)
    }
}

/// Which end caps a cylinder / cone / frustum gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Caps {
    pub bottom: bool,
    pub top: bool,
}

impl Caps {
    /// Both caps.
    pub const BOTH: Caps = Caps {
        bottom: true,
        top: true,
    };
    /// No caps (an open tube).
    pub const NONE: Caps = Caps {
        bottom: false,
        top: false,
    };
    /// Only the top cap (standing on something).
    pub const TOP: Caps = Caps {
        bottom: false,
        top: true,
    };
    /// Only the bottom cap.
    pub const BOTTOM: Caps = Caps {
        bottom: true,
        top: false,
    };
}

const EPS: f32 = 1e-6;

impl Mesh {
    /// An empty mesh.
    pub fn new() -> Mesh {
        Mesh::default()
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Whether the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Appends one vertex and returns its index. `normal` is normalised here.
    pub fn push_vertex(&mut self, position: Vec3, normal: Vec3, uv: Vec2) -> u32 {
        let i = self.positions.len() as u32;
        self.positions.push(position.to_array());
        self.normals.push(normal.normalize_or(Vec3::Y).to_array());
        self.uvs.push(uv.to_array());
        i
    }

    /// Appends one triangle (vertex indices, counter-clockwise seen from the front).
    pub fn push_triangle(&mut self, a: u32, b: u32, c: u32) {
        self.indices.extend_from_slice(&[a, b, c]);
    }

    /// Appends `other` (indices are rebased).
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// Transforms positions by `m` and normals by its inverse transpose (renormalised). A
    /// mirroring transform also flips the winding so that front faces stay counter-clockwise.
    /// UVs are left as they are (they stay metres of surface for rigid transforms).
    pub fn transform(&mut self, m: Mat4) {
        let normal_m = Mat3::from_mat4(m).inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(Vec3::from(*p)).to_array();
        }
        for n in &mut self.normals {
            *n = (normal_m * Vec3::from(*n)).normalize_or(Vec3::Y).to_array();
        }
        if m.determinant() < 0.0 {
            for t in self.indices.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
    }

    /// A transformed copy (see [`Mesh::transform`]).
    pub fn transformed(&self, m: Mat4) -> Mesh {
        let mut out = self.clone();
        out.transform(m);
        out
    }

    /// Translates every position by `t`.
    pub fn translate(&mut self, t: Vec3) {
        for p in &mut self.positions {
            *p = (Vec3::from(*p) + t).to_array();
        }
    }

    /// Reverses every triangle and negates every normal (turns the mesh inside out).
    pub fn flip_faces(&mut self) {
        for t in self.indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
        for n in &mut self.normals {
            *n = (-Vec3::from(*n)).to_array();
        }
    }

    /// Appends a back-facing copy of the triangles added since vertex `start_vertex`, making
    /// that part double sided (leaves, lamp shades, open shells).
    pub fn add_back_faces_from(&mut self, start_vertex: usize) {
        let start_vertex = start_vertex.min(self.positions.len());
        let first_index = self
            .indices
            .iter()
            .position(|&i| i as usize >= start_vertex)
            .unwrap_or(self.indices.len());
        let base = self.positions.len() as u32;
        let offset = base - start_vertex as u32;
        for i in start_vertex..self.positions.len() {
            self.positions.push(self.positions[i]);
            self.normals.push((-Vec3::from(self.normals[i])).to_array());
            self.uvs.push(self.uvs[i]);
        }
        let tris: Vec<u32> = self.indices[first_index..].to_vec();
        for t in tris.chunks_exact(3) {
            self.indices
                .extend_from_slice(&[t[0] + offset, t[2] + offset, t[1] + offset]);
        }
    }

    /// Multiplies every UV by `(su, sv)` (e.g. `1 / repeat_m` to get texture coordinates).
    pub fn scale_uvs(&mut self, su: f32, sv: f32) {
        for uv in &mut self.uvs {
            uv[0] *= su;
            uv[1] *= sv;
        }
    }

    /// Swaps u and v of the vertices from `start_vertex` on (turns wood grain by 90°).
    pub fn swap_uvs_from(&mut self, start_vertex: usize) {
        for uv in self.uvs.iter_mut().skip(start_vertex) {
            uv.swap(0, 1);
        }
    }

    /// Total area of all triangles, square metres.
    pub fn surface_area(&self) -> f32 {
        let mut area = 0.0f64;
        for t in self.indices.chunks_exact(3) {
            let [a, b, c] = self.triangle(t);
            area += f64::from((b - a).cross(c - a).length()) * 0.5;
        }
        area as f32
    }

    /// Axis-aligned bounds `(min, max)` of the vertices, `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.positions.iter().map(|p| Vec3::from(*p));
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// Checks the invariants: equal attribute lengths, index count a multiple of 3, indices in
    /// range, finite positions and UVs, unit normals.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.normals.len() != n || self.uvs.len() != n {
            return Err(format!(
                "attribute lengths differ: {} positions, {} normals, {} uvs",
                n,
                self.normals.len(),
                self.uvs.len()
            ));
        }
        if !self.indices.len().is_multiple_of(3) {
            return Err(format!(
                "{} indices, not a multiple of 3",
                self.indices.len()
            ));
        }
        if let Some(i) = self.indices.iter().find(|&&i| i as usize >= n) {
            return Err(format!("index {i} out of range ({n} vertices)"));
        }
        for (i, p) in self.positions.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(format!("vertex {i} position not finite"));
            }
            if !self.uvs[i].iter().all(|c| c.is_finite()) {
                return Err(format!("vertex {i} uv not finite"));
            }
            let len = Vec3::from(self.normals[i]).length();
            if (len - 1.0).abs() > 1e-3 {
                return Err(format!("vertex {i} normal has length {len}"));
            }
        }
        Ok(())
    }

    fn triangle(&self, t: &[u32]) -> [Vec3; 3] {
        [
            Vec3::from(self.positions[t[0] as usize]),
            Vec3::from(self.positions[t[1] as usize]),
            Vec3::from(self.positions[t[2] as usize]),
        ]
    }

    // ---------------------------------------------------------------------------------------
    // Planar primitives
    // ---------------------------------------------------------------------------------------

    /// A single-sided planar quad with corners `origin`, `origin + right`, `origin + right + up`,
    /// `origin + up`; its front (normal `right × up`) faces the viewer who sees `right` going
    /// right and `up` going up. UVs: `u = p·right̂`, `v = -p·up`̂ (metres, absolute, so adjacent
    /// coplanar quads continue the texture).
    pub fn add_quad(&mut self, origin: Vec3, right: Vec3, up: Vec3) {
        let n = right.cross(up);
        if n.length_squared() < EPS * EPS {
            return;
        }
        let ru = right.normalize();
        let vu = up.normalize();
        let corners = [origin, origin + right, origin + right + up, origin + up];
        let base = self.positions.len() as u32;
        for p in corners {
            self.push_vertex(p, n, Vec2::new(p.dot(ru), -p.dot(vu)));
        }
        self.push_triangle(base, base + 1, base + 2);
        self.push_triangle(base, base + 2, base + 3);
    }

    /// A quad visible from both sides (two coincident faces with opposite normals).
    pub fn add_double_quad(&mut self, origin: Vec3, right: Vec3, up: Vec3) {
        let start = self.positions.len();
        self.add_quad(origin, right, up);
        self.add_back_faces_from(start);
    }

    /// A single flat-shaded triangle, counter-clockwise seen from the front. UVs are the
    /// coordinates in the triangle's plane (metres), with `u` along `b - a`.
    pub fn add_triangle(&mut self, a: Vec3, b: Vec3, c: Vec3) {
        let n = (b - a).cross(c - a);
        if n.length_squared() < EPS * EPS {
            return;
        }
        let n = n.normalize();
        let ua = (b - a).normalize();
        let va = n.cross(ua); // in-plane "up"
        let base = self.positions.len() as u32;
        for p in [a, b, c] {
            self.push_vertex(p, n, Vec2::new(p.dot(ua), -p.dot(va)));
        }
        self.push_triangle(base, base + 1, base + 2);
    }

    /// A thin panel: a box of `size` (x, y, z) centred on `center`, whose large faces are the
    /// front and back. Same as [`Mesh::add_box`] but named for clarity at call sites.
    pub fn add_panel(&mut self, center: Vec3, size: Vec3) {
        self.add_box(center - size * 0.5, center + size * 0.5);
    }

    // ---------------------------------------------------------------------------------------
    // Boxes
    // ---------------------------------------------------------------------------------------

    /// An axis-aligned box with all six faces.
    pub fn add_box(&mut self, min: Vec3, max: Vec3) {
        self.add_box_faces(min, max, BoxFaces::ALL);
    }

    /// An axis-aligned box with only the chosen faces (each face 2 triangles, flat normals).
    pub fn add_box_faces(&mut self, min: Vec3, max: Vec3, faces: BoxFaces) {
        let (lo, hi) = (min.min(max), min.max(max));
        let d = hi - lo;
        let (dx, dy, dz) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
        if faces.contains(BoxFaces::FRONT) {
            self.add_quad(Vec3::new(lo.x, lo.y, hi.z), dx, dy);
        }
        if faces.contains(BoxFaces::BACK) {
            self.add_quad(Vec3::new(hi.x, lo.y, lo.z), -dx, dy);
        }
        if faces.contains(BoxFaces::POS_X) {
            self.add_quad(Vec3::new(hi.x, lo.y, hi.z), -dz, dy);
        }
        if faces.contains(BoxFaces::NEG_X) {
            self.add_quad(Vec3::new(lo.x, lo.y, lo.z), dz, dy);
        }
        if faces.contains(BoxFaces::TOP) {
            self.add_quad(Vec3::new(lo.x, hi.y, hi.z), dx, -dz);
        }
        if faces.contains(BoxFaces::BOTTOM) {
            self.add_quad(Vec3::new(lo.x, lo.y, lo.z), dx, dz);
        }
    }

    /// A box given in its own frame (`min`..`max`), then placed by `xf` (any affine transform:
    /// rotated legs, tilted backs). UVs are computed before the transform.
    pub fn add_box_xf(&mut self, min: Vec3, max: Vec3, faces: BoxFaces, xf: Mat4) {
        let mut b = Mesh::new();
        b.add_box_faces(min, max, faces);
        b.transform(xf);
        self.append(&b);
    }

    /// A box spanning from point `a` to point `b` along its length with a square-ish cross
    /// section `width` (x) × `depth` (across), e.g. a slanted leg or a rail. The cross section is
    /// oriented so that its `width` axis stays as horizontal as possible.
    pub fn add_beam(&mut self, a: Vec3, b: Vec3, width: f32, depth: f32, faces: BoxFaces) {
        let axis = b - a;
        let len = axis.length();
        if len < EPS {
            return;
        }
        let y = axis / len;
        let helper = if y.x.abs() < 0.9 { Vec3::X } else { Vec3::Z };
        let z = helper.cross(y).normalize();
        let x = y.cross(z);
        let m = Mat4::from_cols(x.extend(0.0), y.extend(0.0), z.extend(0.0), a.extend(1.0));
        self.add_box_xf(
            Vec3::new(-width * 0.5, 0.0, -depth * 0.5),
            Vec3::new(width * 0.5, len, depth * 0.5),
            faces,
            m,
        );
    }

    // ---------------------------------------------------------------------------------------
    // Surfaces of revolution
    // ---------------------------------------------------------------------------------------

    /// A surface of revolution about the vertical axis through `center`: `profile` lists
    /// `(radius, height)` points (metres, height relative to `center.y`), swept with `segments`
    /// around. The side facing the viewer is the one on the right of the profile direction as
    /// drawn in the (r, y) plane with r to the right: a profile going *up* faces outward, one
    /// going *down* faces the axis (the inside of a bowl). `z_scale` stretches the shape along z
    /// (elliptic cross sections, e.g. a toilet bowl). With `smooth` the normals are averaged
    /// across profile vertices; a repeated point makes a crease either way. Points at radius 0
    /// close the surface with a fan. The texture seam is at the back (-z).
    pub fn add_lathe(
        &mut self,
        center: Vec3,
        profile: &[[f32; 2]],
        segments: u32,
        z_scale: f32,
        smooth: bool,
    ) {
        let segments = segments.max(3);
        // Split the profile into runs of non-degenerate segments; a repeated point (or every
        // vertex when not smooth) ends a run.
        let mut runs: Vec<Vec<Vec2>> = Vec::new();
        let mut cur: Vec<Vec2> = Vec::new();
        for p in profile.iter().map(|p| Vec2::new(p[0].max(0.0), p[1])) {
            match cur.last() {
                Some(&last) if last.distance(p) < EPS => {
                    if cur.len() >= 2 {
                        runs.push(std::mem::take(&mut cur));
                    }
                    cur = vec![p];
                }
                Some(_) => {
                    cur.push(p);
                    if !smooth {
                        runs.push(std::mem::take(&mut cur));
                        cur = vec![p];
                    }
                }
                None => cur.push(p),
            }
        }
        if cur.len() >= 2 {
            runs.push(cur);
        }
        let mean_scale = (1.0 + z_scale) * 0.5;
        let mut s_total = 0.0f32; // running profile length (v coordinate)
        for run in &runs {
            // Segment normals in the (r, y) plane: right of the direction (dr, dy) -> (dy, -dr).
            let seg_n: Vec<Vec2> = run
                .windows(2)
                .map(|w| {
                    let d = w[1] - w[0];
                    Vec2::new(d.y, -d.x).normalize_or(Vec2::X)
                })
                .collect();
            let base = self.positions.len() as u32;
            let ring = segments + 1;
            for (i, p) in run.iter().enumerate() {
                let n2 = if i == 0 {
                    seg_n[0]
                } else if i == run.len() - 1 {
                    seg_n[i - 1]
                } else {
                    (seg_n[i - 1] + seg_n[i]).normalize_or(seg_n[i])
                };
                if i > 0 {
                    s_total += run[i - 1].distance(*p);
                }
                for j in 0..=segments {
                    let th = j as f32 / segments as f32 * std::f32::consts::TAU;
                    let (s, c) = th.sin_cos();
                    let dir = Vec3::new(s, 0.0, -c);
                    let pos = center + Vec3::new(dir.x * p.x, p.y, dir.z * p.x * z_scale);
                    let n = Vec3::new(dir.x * n2.x, n2.y * 1.0, dir.z * n2.x / z_scale);
                    let uv = Vec2::new(-th * p.x * mean_scale, -s_total);
                    self.push_vertex(pos, n, uv);
                }
            }
            for i in 0..run.len() as u32 - 1 {
                let pole_lo = run[i as usize].x < EPS;
                let pole_hi = run[i as usize + 1].x < EPS;
                if pole_lo && pole_hi {
                    continue;
                }
                for j in 0..segments {
                    let a = base + i * ring + j;
                    let b = base + (i + 1) * ring + j;
                    let c = b + 1;
                    let d = a + 1;
                    if !pole_hi {
                        self.push_triangle(a, b, c);
                    }
                    if !pole_lo {
                        self.push_triangle(a, c, d);
                    }
                }
            }
        }
    }

    /// A horizontal elliptic disc (fan) at `center`, radii `rx`, `rz`, facing up or down.
    pub fn add_disc(&mut self, center: Vec3, rx: f32, rz: f32, segments: u32, up: bool) {
        let segments = segments.max(3);
        let n = if up { Vec3::Y } else { Vec3::NEG_Y };
        let base = self.positions.len() as u32;
        let uv = |p: Vec3| {
            if up {
                Vec2::new(p.x, p.z)
            } else {
                Vec2::new(p.x, -p.z)
            }
        };
        self.push_vertex(center, n, uv(center));
        for j in 0..segments {
            let th = j as f32 / segments as f32 * std::f32::consts::TAU;
            let (s, c) = th.sin_cos();
            let p = center + Vec3::new(s * rx, 0.0, -c * rz);
            self.push_vertex(p, n, uv(p));
        }
        for j in 0..segments {
            let a = base + 1 + j;
            let b = base + 1 + (j + 1) % segments;
            // Seen from above, angle increases clockwise (x = sin, z = -cos), so the
            // counter-clockwise order for an upward face is centre, b, a.
            if up {
                self.push_triangle(base, b, a);
            } else {
                self.push_triangle(base, a, b);
            }
        }
    }

    /// A vertical frustum (cylinder when `r_bottom == r_top`, cone when `r_top == 0`) standing on
    /// `base_center`, with optional caps. `z_scale` makes the cross section elliptic.
    #[expect(
        clippy::too_many_arguments,
        reason = "a frustum's dimensions, each its own argument, like the other primitives'"
    )]
    pub fn add_frustum(
        &mut self,
        base_center: Vec3,
        r_bottom: f32,
        r_top: f32,
        height: f32,
        segments: u32,
        caps: Caps,
        z_scale: f32,
    ) {
        self.add_lathe(
            base_center,
            &[[r_bottom, 0.0], [r_top, height]],
            segments,
            z_scale,
            true,
        );
        if caps.bottom && r_bottom > EPS {
            self.add_disc(base_center, r_bottom, r_bottom * z_scale, segments, false);
        }
        if caps.top && r_top > EPS {
            self.add_disc(
                base_center + Vec3::Y * height,
                r_top,
                r_top * z_scale,
                segments,
                true,
            );
        }
    }

    /// A vertical circular cylinder standing on `base_center`.
    pub fn add_cylinder(
        &mut self,
        base_center: Vec3,
        radius: f32,
        height: f32,
        segments: u32,
        caps: Caps,
    ) {
        self.add_frustum(base_center, radius, radius, height, segments, caps, 1.0);
    }

    /// A vertical circular cone standing on `base_center` (bottom cap optional).
    pub fn add_cone(
        &mut self,
        base_center: Vec3,
        radius: f32,
        height: f32,
        segments: u32,
        bottom_cap: bool,
    ) {
        let caps = Caps {
            bottom: bottom_cap,
            top: false,
        };
        self.add_frustum(base_center, radius, 0.0, height, segments, caps, 1.0);
    }

    /// A cylinder between two arbitrary points (pipes, poles, stems), `segments` around, with
    /// optional caps (`bottom` is the `a` end).
    pub fn add_cylinder_between(
        &mut self,
        a: Vec3,
        b: Vec3,
        radius: f32,
        segments: u32,
        caps: Caps,
    ) {
        let axis = b - a;
        let len = axis.length();
        if len < EPS {
            return;
        }
        let mut c = Mesh::new();
        c.add_cylinder(Vec3::ZERO, radius, len, segments, caps);
        c.transform(frame_from_axis(a, axis / len));
        self.append(&c);
    }

    /// A tube along a polyline (stems, fronds' spines, bent pipes): `points` with one radius
    /// each, `segments` around, open ends. Frames are parallel-transported along the path.
    pub fn add_tube(&mut self, points: &[Vec3], radii: &[f32], segments: u32) {
        if points.len() < 2 || radii.len() != points.len() {
            return;
        }
        let segments = segments.max(3);
        let ring = segments + 1;
        let tangent = |i: usize| -> Vec3 {
            let a = points[i.saturating_sub(1)];
            let b = points[(i + 1).min(points.len() - 1)];
            (b - a).normalize_or(Vec3::Y)
        };
        let t0 = tangent(0);
        let helper = if t0.x.abs() < 0.9 { Vec3::X } else { Vec3::Z };
        let mut side = t0.cross(helper).normalize();
        let base = self.positions.len() as u32;
        let mut s = 0.0f32;
        let mut prev_t = t0;
        for (i, &p) in points.iter().enumerate() {
            let t = tangent(i);
            // Parallel transport of the side vector.
            let axis = prev_t.cross(t);
            if axis.length_squared() > 1e-10 {
                let angle = prev_t.dot(t).clamp(-1.0, 1.0).acos();
                side = glam::Quat::from_axis_angle(axis.normalize(), angle) * side;
            }
            side = (side - t * side.dot(t)).normalize_or(side);
            let other = t.cross(side);
            prev_t = t;
            if i > 0 {
                s += points[i - 1].distance(p);
            }
            let r = radii[i].max(0.0);
            for j in 0..=segments {
                let th = j as f32 / segments as f32 * std::f32::consts::TAU;
                let dir = side * th.cos() + other * th.sin();
                self.push_vertex(p + dir * r, dir, Vec2::new(th * r.max(0.005), -s));
            }
        }
        for i in 0..points.len() as u32 - 1 {
            for j in 0..segments {
                let a = base + i * ring + j;
                let b = base + (i + 1) * ring + j;
                // dir(th) = side cos + other sin with other = t × side: angle increases
                // counter-clockwise around t, so (a, a+1, b+1) winds outward... checked by tests.
                self.push_triangle(a, a + 1, b + 1);
                self.push_triangle(a, b + 1, b);
            }
        }
    }

    // ---------------------------------------------------------------------------------------
    // Spheres
    // ---------------------------------------------------------------------------------------

    /// A low-poly ellipsoid centred on `center` with semi-axes `radii`, `segments` around and
    /// `rings` from pole to pole.
    pub fn add_ellipsoid(&mut self, center: Vec3, radii: Vec3, segments: u32, rings: u32) {
        self.add_ellipsoid_band(center, radii, segments, rings, -1.0, 1.0);
    }

    /// A sphere of `radius`.
    pub fn add_sphere(&mut self, center: Vec3, radius: f32, segments: u32, rings: u32) {
        self.add_ellipsoid(center, Vec3::splat(radius), segments, rings);
    }

    /// Part of an ellipsoid between latitudes `from` and `to`, given as sines of the latitude
    /// in [-1, 1] (-1 = bottom pole, 0 = equator, 1 = top pole): a lower half (bowl) is
    /// `(-1, 0)`. The outside faces outward.
    pub fn add_ellipsoid_band(
        &mut self,
        center: Vec3,
        radii: Vec3,
        segments: u32,
        rings: u32,
        from: f32,
        to: f32,
    ) {
        let rings = rings.max(2);
        let a0 = from.clamp(-1.0, 1.0).asin();
        let a1 = to.clamp(-1.0, 1.0).asin();
        let rx = radii.x.max(EPS);
        // Profile in units of rx horizontally, ry vertically; z handled by z_scale.
        let profile: Vec<[f32; 2]> = (0..=rings)
            .map(|k| {
                let a = a0 + (a1 - a0) * k as f32 / rings as f32;
                let r = a.cos() * rx;
                [if r.abs() < 1e-5 { 0.0 } else { r }, a.sin() * radii.y]
            })
            .collect();
        self.add_lathe(center, &profile, segments, radii.z / rx, true);
    }
}

/// A rigid frame whose +y axis is `axis` (unit) and origin `origin`.
pub fn frame_from_axis(origin: Vec3, axis: Vec3) -> Mat4 {
    let y = axis.normalize_or(Vec3::Y);
    let helper = if y.x.abs() < 0.9 { Vec3::X } else { Vec3::Z };
    let z = helper.cross(y).normalize();
    let x = y.cross(z);
    Mat4::from_cols(
        x.extend(0.0),
        y.extend(0.0),
        z.extend(0.0),
        origin.extend(1.0),
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Every non-degenerate triangle's geometric normal agrees with its vertex normals.
    pub(crate) fn check_winding(m: &Mesh) -> Result<(), String> {
        for (k, t) in m.indices.chunks_exact(3).enumerate() {
            let [a, b, c] = m.triangle(t);
            let g = (b - a).cross(c - a);
            if g.length() < 1e-9 {
                continue;
            }
            let n: Vec3 = t.iter().map(|&i| Vec3::from(m.normals[i as usize])).sum();
            if g.normalize().dot(n.normalize_or_zero()) < 0.2 {
                return Err(format!("triangle {k} winds against its normals"));
            }
        }
        Ok(())
    }

    /// For a mesh around a convex-ish centre, normals point away from it.
    fn check_outward(m: &Mesh, center: Vec3) {
        for (p, n) in m.positions.iter().zip(&m.normals) {
            let d = Vec3::from(*p) - center;
            if d.length() > 1e-4 {
                assert!(
                    d.dot(Vec3::from(*n)) > -1e-4,
                    "normal {n:?} at {p:?} points inward"
                );
            }
        }
    }

    fn full_check(m: &Mesh, center: Vec3) {
        m.validate().unwrap();
        check_winding(m).unwrap();
        check_outward(m, center);
    }

    #[test]
    fn box_is_closed_outward_and_sized() {
        let mut m = Mesh::new();
        m.add_box(Vec3::new(-1.0, 0.0, -0.5), Vec3::new(1.0, 2.0, 0.5));
        assert_eq!(m.triangle_count(), 12);
        full_check(&m, Vec3::new(0.0, 1.0, 0.0));
        assert!((m.surface_area() - 2.0 * (4.0 + 2.0 + 2.0)).abs() < 1e-4);
        let (lo, hi) = m.bounds().unwrap();
        assert_eq!(lo, Vec3::new(-1.0, 0.0, -0.5));
        assert_eq!(hi, Vec3::new(1.0, 2.0, 0.5));
        // Front face UVs are metres: u spans 2 m, v spans 2 m (downward).
        let mut f = Mesh::new();
        f.add_box_faces(Vec3::ZERO, Vec3::new(2.0, 1.0, 1.0), BoxFaces::FRONT);
        let us: Vec<f32> = f.uvs.iter().map(|uv| uv[0]).collect();
        let vs: Vec<f32> = f.uvs.iter().map(|uv| uv[1]).collect();
        let span = |v: &[f32]| {
            v.iter().cloned().fold(f32::MIN, f32::max) - v.iter().cloned().fold(f32::MAX, f32::min)
        };
        assert!((span(&us) - 2.0).abs() < 1e-5 && (span(&vs) - 1.0).abs() < 1e-5);
        // The top of the front face has the smaller v (images upright).
        for (p, uv) in f.positions.iter().zip(&f.uvs) {
            assert!((uv[1] + p[1]).abs() < 1e-5);
        }
        let mut nb = Mesh::new();
        nb.add_box_faces(Vec3::ZERO, Vec3::ONE, BoxFaces::NO_BOTTOM);
        assert_eq!(nb.triangle_count(), 10);
        assert!(nb.normals.iter().all(|n| n[1] > -0.5));
    }

    #[test]
    fn transformed_box_and_beam() {
        let mut m = Mesh::new();
        let xf = Mat4::from_rotation_translation(
            glam::Quat::from_rotation_z(0.3) * glam::Quat::from_rotation_x(-0.2),
            Vec3::new(1.0, 2.0, 3.0),
        );
        m.add_box_xf(Vec3::splat(-0.5), Vec3::splat(0.5), BoxFaces::ALL, xf);
        full_check(&m, Vec3::new(1.0, 2.0, 3.0));
        assert!((m.surface_area() - 6.0).abs() < 1e-4);
        let mut b = Mesh::new();
        let (a, e) = (Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.3, 1.0, 0.1));
        b.add_beam(a, e, 0.04, 0.04, BoxFaces::ALL);
        full_check(&b, (a + e) * 0.5);
        let len = (e - a).length();
        assert!((b.surface_area() - (4.0 * 0.04 * len + 2.0 * 0.0016)).abs() < 1e-4);
        // Mirroring keeps the winding consistent with the normals.
        let mut mir = Mesh::new();
        mir.add_box(Vec3::ZERO, Vec3::ONE);
        mir.transform(Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)));
        full_check(&mir, Vec3::new(-0.5, 0.5, 0.5));
    }

    #[test]
    fn cylinders_cones_frustums() {
        for caps in [Caps::BOTH, Caps::NONE, Caps::TOP] {
            let mut m = Mesh::new();
            m.add_cylinder(Vec3::ZERO, 0.5, 1.0, 16, caps);
            full_check(&m, Vec3::new(0.0, 0.5, 0.0));
            let side = 16 * 2;
            let cap = 16 * (caps.top as usize + caps.bottom as usize);
            assert_eq!(m.triangle_count(), side + cap);
            // The area approaches the true area for 16 segments (within 3 %).
            let true_area = std::f32::consts::TAU * 0.5 * 1.0
                + (caps.top as u8 + caps.bottom as u8) as f32 * std::f32::consts::PI * 0.25;
            assert!((m.surface_area() / true_area - 1.0).abs() < 0.03);
        }
        let mut c = Mesh::new();
        c.add_cone(Vec3::ZERO, 0.5, 1.0, 12, true);
        full_check(&c, Vec3::new(0.0, 0.3, 0.0));
        assert_eq!(c.triangle_count(), 12 + 12);
        let mut f = Mesh::new();
        f.add_frustum(Vec3::ZERO, 0.5, 0.3, 0.4, 10, Caps::BOTH, 1.6);
        full_check(&f, Vec3::new(0.0, 0.2, 0.0));
        let (lo, hi) = f.bounds().unwrap();
        assert!((hi.z - 0.8).abs() < 1e-4 && (lo.z + 0.8).abs() < 0.01);
        let mut p = Mesh::new();
        p.add_cylinder_between(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), 0.05, 8, Caps::BOTH);
        full_check(&p, Vec3::new(0.5, 0.5, 0.0));
    }

    #[test]
    fn lathe_inside_faces_inward_and_uv_arc_length() {
        // A bowl: outside up, over the rim, inside down.
        let profile = [
            [0.1, 0.0],
            [0.3, 0.2],
            [0.3, 0.2],
            [0.27, 0.2],
            [0.27, 0.2],
            [0.08, 0.03],
        ];
        let mut m = Mesh::new();
        m.add_lathe(Vec3::ZERO, &profile, 12, 1.0, true);
        m.validate().unwrap();
        check_winding(&m).unwrap();
        // Inner wall normals point towards the axis (and up), outer ones away.
        for (p, n) in m.positions.iter().zip(&m.normals) {
            let r = Vec2::new(p[0], p[2]).length();
            let radial = Vec2::new(p[0], p[2])
                .normalize_or_zero()
                .dot(Vec2::new(n[0], n[2]));
            if r < 0.26 && p[1] > 0.05 && p[1] < 0.19 {
                assert!(radial < 0.0, "inner wall normal points out");
            }
        }
        // u around a cylinder of radius r spans 2πr metres.
        let mut c = Mesh::new();
        c.add_cylinder(Vec3::ZERO, 0.25, 1.0, 24, Caps::NONE);
        let umin = c.uvs.iter().map(|uv| uv[0]).fold(f32::MAX, f32::min);
        let umax = c.uvs.iter().map(|uv| uv[0]).fold(f32::MIN, f32::max);
        assert!(((umax - umin) - std::f32::consts::TAU * 0.25).abs() < 1e-4);
    }

    #[test]
    fn spheres_and_ellipsoids() {
        let mut s = Mesh::new();
        s.add_sphere(Vec3::new(0.0, 1.0, 0.0), 0.5, 12, 6);
        full_check(&s, Vec3::new(0.0, 1.0, 0.0));
        // Poles close with fans: 12 * (2 * 6 - 2) triangles.
        assert_eq!(s.triangle_count(), 12 * 10);
        let a = s.surface_area();
        let true_a = 4.0 * std::f32::consts::PI * 0.25;
        assert!(a < true_a && a > 0.85 * true_a, "{a} vs {true_a}");
        let mut e = Mesh::new();
        e.add_ellipsoid(Vec3::ZERO, Vec3::new(0.3, 0.1, 0.6), 12, 6);
        full_check(&e, Vec3::ZERO);
        let (lo, hi) = e.bounds().unwrap();
        assert!((hi.y - 0.1).abs() < 1e-5 && (lo.y + 0.1).abs() < 1e-5);
        assert!((hi.z - 0.6).abs() < 0.01 && (hi.x - 0.3).abs() < 0.01);
        let mut h = Mesh::new();
        h.add_ellipsoid_band(Vec3::ZERO, Vec3::splat(1.0), 8, 3, -1.0, 0.0);
        full_check(&h, Vec3::ZERO);
        let (_, hi) = h.bounds().unwrap();
        assert!(hi.y.abs() < 1e-5);
    }

    #[test]
    fn tube_quads_discs_triangles() {
        let pts = [
            Vec3::ZERO,
            Vec3::new(0.0, 0.5, 0.0),
            Vec3::new(0.2, 0.9, 0.0),
            Vec3::new(0.5, 1.1, 0.1),
        ];
        let mut t = Mesh::new();
        t.add_tube(&pts, &[0.03, 0.025, 0.02, 0.01], 6);
        t.validate().unwrap();
        check_winding(&t).unwrap();
        // Each vertex's normal points away from its own path point.
        for (i, p) in pts.iter().enumerate() {
            for j in 0..7 {
                let k = i * 7 + j;
                let d = Vec3::from(t.positions[k]) - *p;
                assert!(d.normalize().dot(Vec3::from(t.normals[k])) > 0.99);
            }
        }
        let mut q = Mesh::new();
        q.add_double_quad(Vec3::ZERO, Vec3::X, Vec3::Y);
        q.validate().unwrap();
        check_winding(&q).unwrap();
        assert_eq!(q.triangle_count(), 4);
        assert!((q.surface_area() - 2.0).abs() < 1e-5);
        let mut d = Mesh::new();
        d.add_disc(Vec3::ZERO, 1.0, 0.5, 16, true);
        d.add_disc(Vec3::ZERO, 1.0, 0.5, 16, false);
        d.validate().unwrap();
        check_winding(&d).unwrap();
        let mut tr = Mesh::new();
        tr.add_triangle(Vec3::ZERO, Vec3::X, Vec3::Y);
        check_winding(&tr).unwrap();
        assert_eq!(tr.normals[0], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn append_transform_validate_catch_errors() {
        let mut a = Mesh::new();
        a.add_box(Vec3::ZERO, Vec3::ONE);
        let mut b = a.transformed(Mat4::from_translation(Vec3::X * 3.0));
        b.append(&a);
        assert_eq!(b.triangle_count(), 24);
        b.validate().unwrap();
        assert!(b.indices.iter().all(|&i| (i as usize) < b.positions.len()));
        let (lo, hi) = b.bounds().unwrap();
        assert_eq!((lo.x, hi.x), (0.0, 4.0));
        let mut bad = a.clone();
        bad.indices.push(0);
        assert!(bad.validate().is_err());
        let mut bad = a.clone();
        bad.indices.extend_from_slice(&[0, 1, 999]);
        assert!(bad.validate().is_err());
        let mut bad = a.clone();
        bad.normals[0] = [0.0, 2.0, 0.0];
        assert!(bad.validate().is_err());
        assert!(Mesh::new().bounds().is_none());
        let mut f = a.clone();
        f.flip_faces();
        assert!(check_winding(&f).is_ok());
        assert!(Vec3::from(f.normals[0]).dot(Vec3::from(a.normals[0])) < 0.0);
    }
}

//! Pinhole cameras: the serde [`CameraSpec`], poses and the projection matrix.

use glam::{Mat4, Quat, Vec3, Vec4};
use serde::{Deserialize, Serialize};

use super::RenderError;

/// Near clipping plane of every camera, metres (geometry closer than this is not drawn).
pub const NEAR_M: f32 = 0.05;
/// Far clipping plane of every camera, metres (geometry farther than this is not drawn).
pub const FAR_M: f32 = 100.0;

/// Largest image side accepted by [`CameraSpec::validate`], pixels.
pub const MAX_SIDE_PX: u32 = 8192;

fn default_depth_min_m() -> f32 {
    0.5
}

fn default_depth_max_m() -> f32 {
    5.0
}

/// A pinhole camera: image size, horizontal field of view and the depth range the depth image
/// is clipped to. Square pixels, principal point at the image centre.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraSpec {
    pub width_px: u32,
    pub height_px: u32,
    /// Horizontal field of view, degrees, in (0, 180).
    pub hfov_deg: f32,
    /// Depth values below this are reported as this, metres.
    #[serde(default = "default_depth_min_m")]
    pub depth_min_m: f32,
    /// Depth values above this, and pixels that see no surface, are reported as this, metres.
    #[serde(default = "default_depth_max_m")]
    pub depth_max_m: f32,
}

/// The named head cameras. Wherever a [`CameraSpec`] is read from JSON (`EnvSpec::camera`, a
/// suite's or a variant's `camera`, the re-ID spec), the preset's name may stand in its place:
/// `"camera": "ieve-release"`; records always hold the numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CameraPreset {
    /// Habitat's IIN challenge (the Stretch head camera Mod-IIN was measured with): 480 wide ×
    /// 640 tall, hfov 42°, depth clipped to [0.5, 5.0] m. The default.
    IinChallenge,
    /// The camera the IEVE release runs with (`XiaohanLei/IEVE` @ 5c177bc). Its task config
    /// (`envs/habitat/configs/tasks/instance_imagenav.yaml`) says `width: 640, height: 480,
    /// hfov: 79`, depth 0.5–10 m, but `envs/habitat/__init__.py` (`construct_envs`) overwrites
    /// every one of those from the arguments before the simulator starts —
    /// `rgb_sensor.width = args.env_frame_width`, `.height = args.env_frame_height`, `.hfov =
    /// args.hfov`, `depth_sensor.min_depth = args.min_depth`, `.max_depth = args.max_depth` —
    /// and `python main.py` (the README's only command) takes `arguments.py`'s defaults:
    /// `--env_frame_width 480`, `--env_frame_height 640`, `--hfov 79`, `--min_depth 0.00`,
    /// `--max_depth 30.0`. The mapping's 4× stride (`ds = args.env_frame_width //
    /// args.frame_width`, 480 // 120) only fits that portrait frame. So: 480 wide × 640 tall,
    /// hfov 79°, depth [0, 30] m — the challenge's frame with almost twice its field.
    IeveRelease,
}

impl CameraPreset {
    pub const ALL: [CameraPreset; 2] = [CameraPreset::IinChallenge, CameraPreset::IeveRelease];

    pub fn name(self) -> &'static str {
        match self {
            CameraPreset::IinChallenge => "iin-challenge",
            CameraPreset::IeveRelease => "ieve-release",
        }
    }

    /// The preset's numbers.
    pub fn spec(self) -> CameraSpec {
        match self {
            CameraPreset::IinChallenge => CameraSpec {
                width_px: 480,
                height_px: 640,
                hfov_deg: 42.0,
                depth_min_m: default_depth_min_m(),
                depth_max_m: default_depth_max_m(),
            },
            CameraPreset::IeveRelease => CameraSpec {
                width_px: 480,
                height_px: 640,
                hfov_deg: 79.0,
                depth_min_m: 0.0,
                depth_max_m: 30.0,
            },
        }
    }

    /// The preset whose numbers `spec` has, if any.
    pub fn of(spec: &CameraSpec) -> Option<CameraPreset> {
        CameraPreset::ALL.into_iter().find(|p| p.spec() == *spec)
    }
}

impl crate::preset::Preset for CameraPreset {
    type Spec = CameraSpec;
    const WHAT: &'static str = "camera";
    const ALL: &'static [CameraPreset] = &CameraPreset::ALL;
    fn name(self) -> &'static str {
        CameraPreset::name(self)
    }
    fn spec(self) -> CameraSpec {
        CameraPreset::spec(self)
    }
}

/// Deserializes a [`CameraSpec`] from its numbers or a [`CameraPreset`]'s name (use with
/// `#[serde(deserialize_with = "spec_or_preset")]`).
pub fn spec_or_preset<'de, D: serde::Deserializer<'de>>(d: D) -> Result<CameraSpec, D::Error> {
    crate::preset::spec_or_preset::<CameraPreset, D>(d)
}

/// The same for an optional camera (`null` or absent: none).
pub fn opt_spec_or_preset<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<CameraSpec>, D::Error> {
    crate::preset::opt_spec_or_preset::<CameraPreset, D>(d)
}

impl CameraSpec {
    /// The agent's head camera of Habitat's IIN challenge ([`CameraPreset::IinChallenge`]).
    pub fn agent() -> Self {
        CameraPreset::IinChallenge.spec()
    }

    /// The goal-image camera: 512 × 512 with the goal's own hfov.
    pub fn goal(hfov_deg: f32) -> Self {
        CameraSpec {
            width_px: 512,
            height_px: 512,
            hfov_deg,
            depth_min_m: default_depth_min_m(),
            depth_max_m: default_depth_max_m(),
        }
    }

    /// Checks sizes, field of view and depth range.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |why: String| Err(RenderError::InvalidCamera(why));
        if self.width_px == 0 || self.height_px == 0 {
            return bad(format!(
                "width_px × height_px = {}×{}: has a zero side",
                self.width_px, self.height_px
            ));
        }
        if self.width_px > MAX_SIDE_PX || self.height_px > MAX_SIDE_PX {
            return bad(format!(
                "width_px × height_px = {}×{}: a side exceeds {MAX_SIDE_PX} px",
                self.width_px, self.height_px
            ));
        }
        if !(self.hfov_deg > 0.0 && self.hfov_deg < 180.0) {
            return bad(format!(
                "hfov_deg = {}: must lie strictly between 0° and 180°",
                self.hfov_deg
            ));
        }
        if !(self.depth_min_m.is_finite() && self.depth_min_m >= 0.0) {
            return bad(format!(
                "depth_min_m {} must be finite and ≥ 0",
                self.depth_min_m
            ));
        }
        if !(self.depth_max_m.is_finite() && self.depth_max_m > self.depth_min_m) {
            return bad(format!(
                "depth_max_m {} must be finite and greater than depth_min_m {}",
                self.depth_max_m, self.depth_min_m
            ));
        }
        if self.depth_max_m > FAR_M {
            return bad(format!(
                "depth_max_m {} exceeds the far plane at {FAR_M} m",
                self.depth_max_m
            ));
        }
        Ok(())
    }

    /// Focal length in pixels: f = (W/2) / tan(hfov/2), the same for both axes.
    pub fn focal_px(&self) -> f32 {
        (self.width_px as f32 * 0.5) / (self.hfov_deg.to_radians() * 0.5).tan()
    }

    /// Vertical field of view, degrees (from the hfov and the aspect ratio).
    pub fn vfov_deg(&self) -> f32 {
        let f = self.focal_px();
        2.0 * ((self.height_px as f32 * 0.5) / f).atan().to_degrees()
    }

    /// Principal point (cx, cy) in pixel indices: ((W-1)/2, (H-1)/2).
    pub fn principal_point_px(&self) -> (f32, f32) {
        (
            (self.width_px as f32 - 1.0) * 0.5,
            (self.height_px as f32 - 1.0) * 0.5,
        )
    }

    /// Direction (camera frame, z = -1) of the ray through the centre of pixel (col, row);
    /// the z-depth of a point on this ray equals its parameter along it.
    pub fn pixel_ray(&self, col: f32, row: f32) -> Vec3 {
        let f = self.focal_px();
        let (cx, cy) = self.principal_point_px();
        Vec3::new((col - cx) / f, (cy - row) / f, -1.0)
    }

    /// Pixel (col, row), as fractional indices, where a camera-frame point projects; `None`
    /// behind the camera.
    pub fn project_px(&self, camera_point: Vec3) -> Option<(f32, f32)> {
        let depth = -camera_point.z;
        if depth <= 0.0 {
            return None;
        }
        let f = self.focal_px();
        let (cx, cy) = self.principal_point_px();
        Some((
            cx + f * camera_point.x / depth,
            cy - f * camera_point.y / depth,
        ))
    }

    /// clip_from_camera for wgpu (depth in [0, 1], near [`NEAR_M`] → 0, far [`FAR_M`] → 1).
    ///
    /// With pixel centres at framebuffer coordinates i + 0.5 this is exactly the pinhole model
    /// with f = [`Self::focal_px`] and the principal point at ((W-1)/2, (H-1)/2).
    pub fn clip_from_camera(&self) -> Mat4 {
        let sx = 1.0 / (self.hfov_deg.to_radians() * 0.5).tan();
        let sy = sx * self.width_px as f32 / self.height_px as f32;
        let a = FAR_M / (NEAR_M - FAR_M);
        let b = NEAR_M * FAR_M / (NEAR_M - FAR_M);
        Mat4::from_cols(
            Vec4::new(sx, 0.0, 0.0, 0.0),
            Vec4::new(0.0, sy, 0.0, 0.0),
            Vec4::new(0.0, 0.0, a, -1.0),
            Vec4::new(0.0, 0.0, b, 0.0),
        )
    }
}

/// world_from_camera of a camera at `position` turned by `yaw_rad` about +y (0 looks along -z;
/// positive turns left, counter-clockwise seen from above, as in Habitat) and tilted by
/// `pitch_rad` about its own +x (positive looks up).
pub fn camera_pose(position: Vec3, yaw_rad: f32, pitch_rad: f32) -> Mat4 {
    Mat4::from_rotation_translation(
        Quat::from_rotation_y(yaw_rad) * Quat::from_rotation_x(pitch_rad),
        position,
    )
}

/// A camera and where it is: one entry of a batched render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraView {
    pub camera: CameraSpec,
    pub world_from_camera: Mat4,
}

#[cfg(test)]
#[expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]
mod tests {
    use super::*;
    use crate::preset::Preset;

    #[test]
    fn yaw_and_pitch_follow_habitat() {
        let fwd = |m: Mat4| m.transform_vector3(Vec3::NEG_Z);
        let left = camera_pose(Vec3::ZERO, std::f32::consts::FRAC_PI_2, 0.0);
        assert!((fwd(left) - Vec3::NEG_X).length() < 1e-6);
        let up = camera_pose(Vec3::ZERO, 0.0, 0.3);
        assert!(fwd(up).y > 0.0);
        let p = camera_pose(Vec3::new(1.0, 2.0, 3.0), 0.4, -0.2);
        assert!((p.transform_point3(Vec3::ZERO) - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-6);
        // Pitch does not roll: the camera's +x stays horizontal.
        assert!(p.transform_vector3(Vec3::X).y.abs() < 1e-6);
    }

    #[test]
    fn projection_is_the_pinhole() {
        let cam = CameraSpec::agent();
        let clip = cam.clip_from_camera();
        for (col, row) in [(0.0, 0.0), (479.0, 639.0), (100.0, 500.0), (239.5, 319.5)] {
            let p = cam.pixel_ray(col, row) * 2.7;
            let c = clip * p.extend(1.0);
            let ndc = c.truncate() / c.w;
            let fb_x = (ndc.x + 1.0) * 0.5 * cam.width_px as f32 - 0.5;
            let fb_y = (1.0 - ndc.y) * 0.5 * cam.height_px as f32 - 0.5;
            assert!((fb_x - col).abs() < 1e-3 && (fb_y - row).abs() < 1e-3);
            let (pc, pr) = cam.project_px(p).expect("in front");
            assert!((pc - col).abs() < 1e-3 && (pr - row).abs() < 1e-3);
        }
        let at = |d: f32| {
            let c = clip * Vec4::new(0.0, 0.0, -d, 1.0);
            c.z / c.w
        };
        assert!(at(NEAR_M).abs() < 1e-6 && (at(FAR_M) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn presets_parse_by_name_and_from_json() {
        for p in CameraPreset::ALL {
            assert!(p.spec().validate().is_ok());
            assert_eq!(CameraPreset::parse(p.name()), Ok(p));
            assert_eq!(CameraPreset::of(&p.spec()), Some(p));
            let json = serde_json::to_string(p.name()).unwrap();
            let mut de = serde_json::Deserializer::from_str(&json);
            assert_eq!(spec_or_preset(&mut de).unwrap(), p.spec());
        }
        let release = CameraPreset::IeveRelease.spec();
        assert_eq!((release.width_px, release.height_px), (480, 640));
        assert_eq!(release.hfov_deg, 79.0);
        let numbers = serde_json::to_string(&release).unwrap();
        let mut de = serde_json::Deserializer::from_str(&numbers);
        assert_eq!(spec_or_preset(&mut de).unwrap(), release);
        let mut de = serde_json::Deserializer::from_str("\"habitat\"");
        let err = spec_or_preset(&mut de).unwrap_err().to_string();
        assert!(err.contains("unknown camera preset \"habitat\""), "{err}");
        assert!(err.contains("iin-challenge, ieve-release"), "{err}");
    }

    #[test]
    fn validate_rejects_nonsense() {
        assert!(CameraSpec::agent().validate().is_ok());
        assert!(CameraSpec::goal(120.0).validate().is_ok());
        let mut c = CameraSpec::agent();
        c.hfov_deg = 180.0;
        assert!(c.validate().is_err());
        let mut c = CameraSpec::agent();
        c.width_px = 0;
        assert!(c.validate().is_err());
        let mut c = CameraSpec::agent();
        c.depth_max_m = 0.4;
        assert!(c.validate().is_err());
        let json = r#"{"width_px":64,"height_px":32,"hfov_deg":90}"#;
        let c: CameraSpec = serde_json::from_str(json).expect("parses");
        assert_eq!((c.depth_min_m, c.depth_max_m), (0.5, 5.0));
        assert!(c.validate().is_ok());
    }
}

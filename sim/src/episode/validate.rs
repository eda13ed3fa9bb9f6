//! Validation of episodes and goals: structural checks (finite numbers, unit quaternions, start
//! rotations about +y, ranges, goal keys and ids that agree) always; scene and object checks
//! when [`Checks`] is given the known scenes or their annotations.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;
use std::str::FromStr;

use ieve_scenes::{Annotation, Category};

use super::error::{EpisodeError, InvalidValue, Location, Problem};
use super::types::{Episode, Goal};
use super::{goal_key, scene_basename};

/// Default largest accepted deviation of a quaternion's norm from 1 (and of a start rotation's
/// x and z components from 0). Habitat's files store 5 or more decimals.
pub const UNIT_TOLERANCE: f32 = 1.0e-3;

/// Tells whether a `scene_id` resolves to a scene.
type SceneResolver<'a> = Box<dyn Fn(&str) -> bool + 'a>;

/// What to check beyond the structure: which scenes exist and what objects they hold.
///
/// - Without a resolver, known scenes or annotations, any `scene_id` is accepted.
/// - With annotations, every episode's scene must have one (else [`Problem::UnknownScene`]),
///   and goals are checked against it: the object id must be an instance of the scene and the
///   goal's category the instance's.
pub struct Checks<'a> {
    scene_exists: Option<SceneResolver<'a>>,
    annotations: Option<BTreeMap<String, &'a Annotation>>,
    /// Largest accepted `| |q| − 1 |` (and start-rotation `|x|`, `|z|`).
    pub unit_tolerance: f32,
}

impl Default for Checks<'_> {
    fn default() -> Self {
        Checks {
            scene_exists: None,
            annotations: None,
            unit_tolerance: UNIT_TOLERANCE,
        }
    }
}

impl fmt::Debug for Checks<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Checks")
            .field("scene_resolver", &self.scene_exists.is_some())
            .field(
                "annotations",
                &self
                    .annotations
                    .as_ref()
                    .map(|a| a.keys().collect::<Vec<_>>()),
            )
            .field("unit_tolerance", &self.unit_tolerance)
            .finish()
    }
}

impl<'a> Checks<'a> {
    /// Structural checks only.
    pub fn new() -> Self {
        Self::default()
    }

    /// Accept a `scene_id` only if `exists(scene_id)` (e.g. the scene file is on disk).
    pub fn with_scene_resolver(mut self, exists: impl Fn(&str) -> bool + 'a) -> Self {
        self.scene_exists = Some(Box::new(exists));
        self
    }

    /// Accept a `scene_id` only if its basename (see [`scene_basename`]) is one of `names`.
    pub fn with_known_scenes<I, S>(self, names: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        let names: BTreeSet<String> = names
            .into_iter()
            .map(|n| scene_basename(n.as_ref()).to_string())
            .collect();
        self.with_scene_resolver(move |scene_id| names.contains(scene_basename(scene_id)))
    }

    /// Check objects against these annotations, keyed by the basename of `Annotation::scene`.
    pub fn with_annotations<I>(mut self, annotations: I) -> Self
    where
        I: IntoIterator<Item = &'a Annotation>,
    {
        let map = self.annotations.get_or_insert_with(BTreeMap::new);
        for a in annotations {
            map.insert(scene_basename(&a.scene).to_string(), a);
        }
        self
    }

    /// Sets [`Checks::unit_tolerance`].
    pub fn with_unit_tolerance(mut self, tolerance: f32) -> Self {
        self.unit_tolerance = tolerance;
        self
    }

    fn scene_known(&self, scene_id: &str) -> bool {
        let by_resolver = self.scene_exists.as_ref().is_none_or(|f| f(scene_id));
        let by_annotation = self
            .annotations
            .as_ref()
            .is_none_or(|a| a.contains_key(scene_basename(scene_id)));
        by_resolver && by_annotation
    }

    fn annotation(&self, scene: &str) -> Option<&'a Annotation> {
        self.annotations.as_ref()?.get(scene).copied()
    }
}

/// Builds [`EpisodeError::Invalid`] errors for one location of one file.
struct At<'p> {
    path: &'p Path,
    location: Location,
}

impl At<'_> {
    fn err(&self, field: impl Into<String>, problem: Problem) -> EpisodeError {
        EpisodeError::Invalid(Box::new(InvalidValue {
            path: self.path.to_path_buf(),
            location: self.location.clone(),
            field: field.into(),
            problem,
        }))
    }

    fn finite(&self, field: &str, values: &[f32]) -> Result<(), EpisodeError> {
        match values.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) if values.len() == 1 => {
                Err(self.err(field, Problem::NotFinite { value: values[i] }))
            }
            Some(i) => Err(self.err(
                format!("{field}[{i}]"),
                Problem::NotFinite { value: values[i] },
            )),
        }
    }

    fn range(
        &self,
        field: &str,
        v: f32,
        lo: f32,
        hi: f32,
        expected: &'static str,
    ) -> Result<(), EpisodeError> {
        self.finite(field, &[v])?;
        if v < lo || v > hi {
            return Err(self.err(field, Problem::OutOfRange { value: v, expected }));
        }
        Ok(())
    }

    fn unit(&self, field: &str, q: &[f32; 4], tolerance: f32) -> Result<(), EpisodeError> {
        self.finite(field, q)?;
        let norm = q.iter().map(|c| c * c).sum::<f32>().sqrt();
        if (norm - 1.0).abs() > tolerance {
            return Err(self.err(field, Problem::NonUnitQuaternion { norm }));
        }
        Ok(())
    }

    fn category(&self, field: &str, name: &str) -> Result<Category, EpisodeError> {
        Category::from_str(name).map_err(|_| {
            self.err(
                field,
                Problem::UnknownCategory {
                    name: name.to_string(),
                },
            )
        })
    }
}

/// Checks one goal of `path`'s `goals` map.
#[expect(
    clippy::too_many_lines,
    reason = "one goal's checks, field by field, each naming its field in its error"
)]
pub(crate) fn check_goal(
    path: &Path,
    key: &str,
    goal: &Goal,
    checks: &Checks<'_>,
) -> Result<(), EpisodeError> {
    let at = At {
        path,
        location: Location::Goal {
            key: key.to_string(),
        },
    };
    let suffix = format!("_{}", goal.object_id);
    let Some(scene) = key.strip_suffix(&suffix) else {
        return Err(at.err(
            "object_id",
            Problem::GoalKeyMismatch {
                object_id: goal.object_id,
            },
        ));
    };
    at.finite("position", &goal.position)?;
    let category = at.category("object_category", &goal.object_category)?;
    at.range(
        "object_surface_area",
        goal.object_surface_area,
        0.0,
        f32::MAX,
        ">= 0",
    )?;
    if goal.view_points.is_empty() {
        return Err(at.err("view_points", Problem::NoViewPoints));
    }
    for (i, v) in goal.view_points.iter().enumerate() {
        let field = format!("view_points[{i}]");
        at.finite(
            &format!("{field}.agent_state.position"),
            &v.agent_state.position,
        )?;
        at.unit(
            &format!("{field}.agent_state.rotation"),
            &v.agent_state.rotation,
            checks.unit_tolerance,
        )?;
        at.finite(&format!("{field}.iou"), &[v.iou])?;
    }
    for (i, g) in goal.image_goals.iter().enumerate() {
        let field = format!("image_goals[{i}]");
        at.finite(&format!("{field}.position"), &g.position)?;
        at.unit(
            &format!("{field}.rotation"),
            &g.rotation,
            checks.unit_tolerance,
        )?;
        at.range(
            &format!("{field}.frame_coverage"),
            g.frame_coverage,
            0.0,
            1.0,
            "0..=1",
        )?;
        at.range(
            &format!("{field}.object_coverage"),
            g.object_coverage,
            0.0,
            1.0,
            "0..=1",
        )?;
        at.range(
            &format!("{field}.hfov"),
            g.hfov,
            f32::MIN_POSITIVE,
            179.999,
            "0 < hfov < 180 degrees",
        )?;
        if let Some(j) = g.image_dimensions.iter().position(|&d| d == 0) {
            return Err(at.err(
                format!("{field}.image_dimensions[{j}]"),
                Problem::OutOfRange {
                    value: 0.0,
                    expected: "> 0 pixels",
                },
            ));
        }
    }
    if let Some(annotation) = checks.annotation(scene) {
        let Some(instance) = annotation.instance(goal.object_id) else {
            return Err(at.err(
                "object_id",
                Problem::UnknownObject {
                    object_id: goal.object_id,
                    scene: scene.to_string(),
                },
            ));
        };
        if instance.category != Some(category) {
            return Err(at.err(
                "object_category",
                Problem::CategoryMismatch {
                    expected: instance
                        .category
                        .map_or_else(|| instance.class.clone(), |c| c.habitat_name().to_string()),
                    found: goal.object_category.clone(),
                },
            ));
        }
    }
    Ok(())
}

/// Checks episode `index` of `path` against the dataset's goals.
pub(crate) fn check_episode(
    path: &Path,
    index: usize,
    episode: &Episode,
    goals: &BTreeMap<String, Goal>,
    checks: &Checks<'_>,
) -> Result<(), EpisodeError> {
    let at = At {
        path,
        location: Location::Episode {
            index,
            episode_id: episode.episode_id.clone(),
        },
    };
    if !checks.scene_known(&episode.scene_id) {
        return Err(at.err(
            "scene_id",
            Problem::UnknownScene {
                scene_id: episode.scene_id.clone(),
            },
        ));
    }
    at.finite("start_position", &episode.start_position)?;
    let q = &episode.start_rotation;
    at.unit("start_rotation", q, checks.unit_tolerance)?;
    if q[0].abs() > checks.unit_tolerance || q[2].abs() > checks.unit_tolerance {
        return Err(at.err("start_rotation", Problem::NotAboutUp { rotation: *q }));
    }
    at.range(
        "info.geodesic_distance",
        episode.info.geodesic_distance,
        0.0,
        f32::MAX,
        ">= 0 m",
    )?;
    at.range(
        "info.euclidean_distance",
        episode.info.euclidean_distance,
        0.0,
        f32::MAX,
        ">= 0 m",
    )?;
    let category = at.category("object_category", &episode.object_category)?;
    let Some(object_id) = episode.goal_object_id_u32() else {
        return Err(at.err(
            "goal_object_id",
            Problem::BadObjectId {
                value: episode.goal_object_id.clone(),
            },
        ));
    };
    let key = goal_key(episode.scene_name(), &episode.goal_object_id);
    let Some(goal) = goals.get(&key) else {
        return Err(at.err("goal_object_id", Problem::MissingGoal { key }));
    };
    if goal.object_id != object_id {
        return Err(at.err(
            "goal_object_id",
            Problem::ObjectIdMismatch {
                episode: episode.goal_object_id.clone(),
                goal: goal.object_id,
            },
        ));
    }
    if Category::from_str(&goal.object_category).ok() != Some(category) {
        return Err(at.err(
            "object_category",
            Problem::CategoryMismatch {
                expected: goal.object_category.clone(),
                found: episode.object_category.clone(),
            },
        ));
    }
    if episode.goal_image_id as usize >= goal.image_goals.len() {
        return Err(at.err(
            "goal_image_id",
            Problem::GoalImageOutOfRange {
                goal_image_id: episode.goal_image_id,
                image_goals: goal.image_goals.len(),
            },
        ));
    }
    let unknown_object = checks
        .annotation(episode.scene_name())
        .is_some_and(|a| a.instance(object_id).is_none());
    if unknown_object {
        return Err(at.err(
            "goal_object_id",
            Problem::UnknownObject {
                object_id,
                scene: episode.scene_name().to_string(),
            },
        ));
    }
    Ok(())
}

//! Navigation geometry: where the agent may stand, and how far it is to walk.
//!
//! Like habitat-sim's `PathFinder`, this module depends only on the scene's triangles and plain
//! in/out types; it knows nothing of rendering or physics.
//!
//! - [`NavSpec`]: the agent's cylinder (radius, height, step height), the cell size and the
//!   floor height (given, or detected as the height with the most upward-facing area).
//! - [`NavGrid::build`] rasterises one floor of a [`ieve_scenes::Scene`] into a 2-D grid over its
//!   x/z bounds. A cell is *floor* when an upward-facing triangle (normal.y > 0.9) lies within
//!   `max_climb_m` of the floor height above its centre; an *obstacle* when any triangle passes
//!   through the slab (floor + max_climb, floor + agent_height) over its closed square (exact
//!   triangle/column clipping, so thin walls never leak); *navigable* when it is floor, not an
//!   obstacle, and its centre lies at least `agent_radius_m` (in x/z) from every triangle's part
//!   inside that slab and from the square of every cell without floor — the exact clearance of
//!   the agent's cylinder, computed against the triangles themselves (`clearance.rs`), so a
//!   gap between two obstacles is open exactly when it is at least the agent's diameter wide
//!   and a cell centre lies within the band the centre may use. Navigable cells form 4-connected
//!   [`Island`]s. Point queries: [`NavGrid::is_navigable`], [`NavGrid::snap`],
//!   [`NavGrid::island`], [`NavGrid::island_radius`], [`NavGrid::sample_navigable`].
//! - [`NavGrid::distance_field`] solves the Eikonal equation from one or many goals by the fast
//!   marching method (second-order upwind, exact start next to the goals):
//!   a [`DistanceField`] gives the geodesic distance anywhere on navigable space
//!   ([`DistanceField::distance`]) and where to drive next ([`DistanceField::next_waypoint`]);
//!   [`NavGrid::geodesic_distance`] and [`NavGrid::shortest_path`] are the one-shot forms.
//!
//! - [`march_grid`]: the same fast-marching core over any 2-D passability mask (an agent's
//!   occupancy map), in cell units, from sources with given start values.
//!
//! Data flows one way: `Scene` + `NavSpec` → `NavGrid` → `DistanceField` per goal set. All of it
//! is deterministic (no threads, no hashing); [`SplitMix64`] is a seedable source for sampling.
//!
//! Units: metres; the y of query points is ignored (one floor), returned points lie on the
//! floor height of their cell.

mod clearance;
mod edt;
mod field;
mod grid;
mod march;
mod rng;
mod spec;

pub use field::{DistanceField, ShortestPath, Waypoint};
pub use grid::{Island, MAX_CELLS, NO_ISLAND, NavGrid, UP_NORMAL_Y};
pub use march::{GridMarch, march_grid, march_grid_within};
pub use rng::SplitMix64;
pub use spec::{NavError, NavSpec};

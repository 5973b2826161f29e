//! Which particles can touch each wall before the next neighbour build:
//! the fast stages test only those against the walls.

use crate::walls::WallShape;
use crate::world::World;

/// Per wall, the particles that can touch it before the next neighbour
/// build: those within 1.5 skins of contact. Between builds no particle
/// moves more than half a skin from where the pairs were listed (else the
/// neighbours are rebuilt, see
/// [`crate::neighbours::VerletList::needs_rebuild`]), so a particle listed
/// here, at a build or between two, moves at most one skin before the
/// next; the lists are made again at each build and whenever a wall has
/// moved half a skin since its list was made, which covers the rest. A
/// contact that is not listed is open (it was farther than 1.5 skins from
/// the wall, which has not come half a skin closer, and the particle not a
/// skin). With fewer than two particles there are no neighbour builds:
/// every particle is listed.
#[derive(Debug, Clone)]
pub(crate) struct NearWalls {
    /// Per wall: its particles, sorted.
    pub(crate) lists: Vec<Vec<u32>>,
    /// The particles near any wall, sorted.
    pub(crate) any: Vec<u32>,
    /// Each wall's shape when listed.
    shapes: Vec<WallShape>,
    /// Neighbour builds the lists were made for.
    builds: u64,
}

impl Default for NearWalls {
    fn default() -> Self {
        NearWalls {
            lists: Vec::new(),
            any: Vec::new(),
            shapes: Vec::new(),
            builds: u64::MAX,
        }
    }
}

impl NearWalls {
    /// Each listed (particle, wall), wall by wall, each wall's particles in
    /// order: a particle meets its walls in wall order, as in a walk over
    /// (particle, wall); the stages sort what they keep of it back into
    /// that walk's order.
    pub(crate) fn each(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.lists
            .iter()
            .enumerate()
            .flat_map(|(wi, near)| near.iter().map(move |&i| (i as usize, wi)))
    }

    /// Makes the lists again where they may no longer hold.
    pub(crate) fn refresh(&mut self, world: &World) {
        let skin = world.neighbours.skin;
        let n = world.particles.len();
        let moved = |a: &WallShape, b: &WallShape| match (a, b) {
            (WallShape::Plane { point: p, normal: u }, WallShape::Plane { point: q, normal: v }) => {
                (u == v).then(|| (p - q).norm())
            }
            (
                WallShape::Cylinder {
                    axis_x: x,
                    axis_y: y,
                    radius: r,
                },
                WallShape::Cylinder {
                    axis_x: x2,
                    axis_y: y2,
                    radius: r2,
                },
            ) => (r == r2).then(|| (x - x2).hypot(y - y2)),
            _ => None,
        };
        let fresh = n >= 2
            && self.builds == world.neighbours.builds
            && self.lists.len() == world.walls.len()
            && world
                .walls
                .iter()
                .zip(&self.shapes)
                .all(|(w, old)| moved(&w.shape, old).is_some_and(|d| d < 0.5 * skin));
        if fresh {
            return;
        }
        let p = &world.particles;
        self.lists.resize_with(world.walls.len(), Vec::new);
        for (near, wall) in self.lists.iter_mut().zip(&world.walls) {
            near.clear();
            if n < 2 {
                near.extend(0..n as u32);
            } else {
                near.extend((0..n as u32).filter(|&i| {
                    wall.touch(&p.position[i as usize], p.radius[i as usize], 1.5 * skin)
                        .is_some()
                }));
            }
        }
        self.any.clear();
        for near in &self.lists {
            self.any.extend_from_slice(near);
        }
        self.any.sort_unstable();
        self.any.dedup();
        self.shapes = world.walls.iter().map(|w| w.shape.clone()).collect();
        self.builds = world.neighbours.builds;
    }
}

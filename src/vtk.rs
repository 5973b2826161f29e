//! ParaView output (`output.vtk`): the particles as VTK XML unstructured
//! grids (`.vtu`, one vertex a particle, with radius, velocity, spin and
//! contacts by state), the walls as VTK XML polygon data (`.vtp`: planes as
//! squares spanning the particles, the cylinder as a ring of quads), and a
//! `.pvd` collection of each over time. Plain ASCII XML written here: the
//! format needs a dozen tags, and reading it back is tested.

use std::fmt::Write;
use std::path::Path;

use crate::error::Result;
use crate::output_dir::write_atomic;
use crate::particles::Vec3;
use crate::step::Stepper;
use crate::walls::WallShape;
use crate::world::World;

/// Frames written so far: (time, particle file, wall file), relative to the output folder.
#[derive(Debug, Default, Clone)]
pub struct Frames {
    pub frames: Vec<(f64, String, String)>,
}

fn data_array(s: &mut String, name: &str, components: usize, values: impl Iterator<Item = f64>) {
    let _ = write!(
        s,
        "        <DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"ascii\">\n          "
    );
    for v in values {
        let _ = write!(s, "{v:.9e} ");
    }
    s.push_str("\n        </DataArray>\n");
}

fn vec_values(v: &[Vec3]) -> impl Iterator<Item = f64> + '_ {
    v.iter().flat_map(|x| [x.x, x.y, x.z])
}

/// The particles now, as a `.vtu` document.
pub fn particles_vtu(world: &World, stepper: &Stepper) -> String {
    let p = &world.particles;
    let n = p.len();
    let states = crate::observe::contact_states(world, &stepper.forces);
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <UnstructuredGrid>\n",
    );
    let _ = writeln!(s, "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    s.push_str("      <Points>\n");
    data_array(&mut s, "position", 3, vec_values(&p.position));
    s.push_str("      </Points>\n      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    data_array(&mut s, "radius", 1, p.radius.iter().copied());
    data_array(&mut s, "velocity", 3, vec_values(&p.velocity));
    data_array(&mut s, "spin", 3, vec_values(&p.angular_velocity));
    data_array(
        &mut s,
        "contacts",
        1,
        states.iter().map(|c| (c[0] + c[1] + c[2]) as f64),
    );
    data_array(&mut s, "static_contacts", 1, states.iter().map(|c| c[0] as f64));
    data_array(&mut s, "rolling_contacts", 1, states.iter().map(|c| c[1] as f64));
    data_array(&mut s, "sliding_contacts", 1, states.iter().map(|c| c[2] as f64));
    s.push_str("      </PointData>\n      <Cells>\n");
    let ints = |s: &mut String, name: &str, values: &mut dyn Iterator<Item = usize>| {
        let _ = write!(
            s,
            "        <DataArray type=\"Int64\" Name=\"{name}\" format=\"ascii\">\n          "
        );
        for v in values {
            let _ = write!(s, "{v} ");
        }
        s.push_str("\n        </DataArray>\n");
    };
    ints(&mut s, "connectivity", &mut (0..n));
    ints(&mut s, "offsets", &mut (1..=n));
    // 1: VTK_VERTEX.
    ints(&mut s, "types", &mut std::iter::repeat_n(1, n));
    s.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// The walls now, as a `.vtp` document: each plane a square centred on the
/// particles' footprint on it, the cylinder a ring of 48 quads over the
/// particles' height.
pub fn walls_vtp(world: &World) -> String {
    let p = &world.particles;
    let (lo, hi) = p.position.iter().zip(&p.radius).fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), (x, r)| (lo.inf(&(x - Vec3::repeat(*r))), hi.sup(&(x + Vec3::repeat(*r)))),
    );
    let (centre, size) = if p.is_empty() {
        (Vec3::zeros(), 1.0)
    } else {
        (0.5 * (lo + hi), (hi - lo).max().max(1e-9))
    };
    let mut points: Vec<Vec3> = Vec::new();
    let mut polys: Vec<Vec<usize>> = Vec::new();
    let mut wall_of: Vec<usize> = Vec::new();
    for (w, wall) in world.walls.iter().enumerate() {
        match wall.shape {
            WallShape::Plane { point, normal } => {
                let a = if normal.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
                let u = normal.cross(&a).normalize() * size;
                let v = normal.cross(&u);
                let c = centre - (centre - point).dot(&normal) * normal;
                let base = points.len();
                points.extend([c - u - v, c + u - v, c + u + v, c - u + v]);
                polys.push((base..base + 4).collect());
                wall_of.push(w);
            }
            WallShape::Cylinder { axis_x, axis_y, radius } => {
                let k = 48;
                let base = points.len();
                for i in 0..k {
                    let phi = 2.0 * std::f64::consts::PI * i as f64 / k as f64;
                    let (x, y) = (axis_x + radius * phi.cos(), axis_y + radius * phi.sin());
                    points.push(Vec3::new(x, y, lo.z.min(hi.z)));
                    points.push(Vec3::new(x, y, hi.z.max(lo.z)));
                }
                for i in 0..k {
                    let j = (i + 1) % k;
                    polys.push(vec![base + 2 * i, base + 2 * j, base + 2 * j + 1, base + 2 * i + 1]);
                    wall_of.push(w);
                }
            }
        }
    }
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <PolyData>\n",
    );
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{}\" NumberOfPolys=\"{}\">",
        points.len(),
        polys.len()
    );
    s.push_str("      <Points>\n");
    data_array(&mut s, "position", 3, vec_values(&points));
    s.push_str("      </Points>\n      <CellData Scalars=\"wall\">\n");
    data_array(&mut s, "wall", 1, wall_of.iter().map(|&w| w as f64));
    data_array(
        &mut s,
        "normal_load",
        1,
        wall_of.iter().map(|&w| world.walls[w].normal_load),
    );
    s.push_str("      </CellData>\n      <Polys>\n");
    let _ = write!(
        s,
        "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n          "
    );
    for q in &polys {
        for v in q {
            let _ = write!(s, "{v} ");
        }
    }
    let _ = write!(
        s,
        "\n        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n          "
    );
    let mut end = 0;
    for q in &polys {
        end += q.len();
        let _ = write!(s, "{end} ");
    }
    s.push_str("\n        </DataArray>\n      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}

impl Frames {
    /// Writes frame number `self.frames.len()` of the world into `out/vtk/`.
    pub fn write(&mut self, world: &World, stepper: &Stepper, out: &Path) -> Result<()> {
        let dir = out.join("vtk");
        std::fs::create_dir_all(&dir).map_err(|e| crate::error::Error::io(&dir, e))?;
        let k = self.frames.len();
        let (pf, wf) = (format!("vtk/particles_{k:06}.vtu"), format!("vtk/walls_{k:06}.vtp"));
        write_atomic(&out.join(&pf), particles_vtu(world, stepper).as_bytes())?;
        write_atomic(&out.join(&wf), walls_vtp(world).as_bytes())?;
        self.frames.push((world.time, pf, wf));
        Ok(())
    }

    /// Writes `particles.pvd` and `walls.pvd`, the collections over time.
    pub fn collections(&self, out: &Path) -> Result<()> {
        for (name, pick) in [("particles.pvd", 0usize), ("walls.pvd", 1)] {
            let mut s = String::from(
                "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n",
            );
            for (t, pf, wf) in &self.frames {
                let file = if pick == 0 { pf } else { wf };
                let _ = writeln!(
                    s,
                    "    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{file}\"/>"
                );
            }
            s.push_str("  </Collection>\n</VTKFile>\n");
            write_atomic(&out.join(name), s.as_bytes())?;
        }
        Ok(())
    }
}

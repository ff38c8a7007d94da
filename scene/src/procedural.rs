//! Seeded procedural cars: sedan, hatchback, SUV, pickup, sports car, van
//! and wagon. Each car is a body (a side profile extruded across the car),
//! a cabin with glass windows under a roof, four wheels with hubs, and
//! head and tail lights. Cars are built facing +z with every part placed
//! symmetrically about x = 0, then turned to the common convention (front
//! +x, y up, symmetric under z → −z: mirror-symmetric about their long
//! axis, as the paper assumes, Sec. 2.8) and normalised like ShapeNet.

use super::{Material, Mesh};
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The kinds of car the generator makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum CarKind {
    Sedan,
    Hatchback,
    Suv,
    Pickup,
    Sports,
    Van,
    Wagon,
}

impl CarKind {
    pub const ALL: [CarKind; 7] = [
        CarKind::Sedan,
        CarKind::Hatchback,
        CarKind::Suv,
        CarKind::Pickup,
        CarKind::Sports,
        CarKind::Van,
        CarKind::Wagon,
    ];

    /// A lower-case name (`sedan`, `suv`, …).
    pub fn name(self) -> &'static str {
        match self {
            CarKind::Sedan => "sedan",
            CarKind::Hatchback => "hatchback",
            CarKind::Suv => "suv",
            CarKind::Pickup => "pickup",
            CarKind::Sports => "sports",
            CarKind::Van => "van",
            CarKind::Wagon => "wagon",
        }
    }
}

/// The proportions of one car, in metres before normalisation.
#[derive(Clone, Debug, PartialEq)]
pub struct CarSpec {
    pub kind: CarKind,
    pub length: f32,
    pub width: f32,
    pub clearance: f32,
    pub body_height: f32,
    /// Cabin start and end along the length, as fractions from the rear.
    pub cabin: (f32, f32),
    pub cabin_height: f32,
    pub wheel_radius: f32,
    pub paint: Vec3,
    pub glossy: bool,
}

const PAINTS: [[f32; 3]; 12] = [
    [0.70, 0.05, 0.05],
    [0.05, 0.20, 0.65],
    [0.85, 0.85, 0.82],
    [0.08, 0.08, 0.09],
    [0.55, 0.56, 0.58],
    [0.90, 0.55, 0.05],
    [0.10, 0.45, 0.15],
    [0.95, 0.80, 0.10],
    [0.35, 0.10, 0.45],
    [0.05, 0.50, 0.60],
    [0.45, 0.25, 0.12],
    [0.60, 0.75, 0.90],
];

impl CarSpec {
    /// A random car of `kind`; proportions vary by ±10 % around the kind's norm.
    pub fn random(kind: CarKind, rng: &mut impl Rng) -> CarSpec {
        let (l, w, c, bh, cab, ch, wr) = match kind {
            CarKind::Sedan => (4.6, 1.8, 0.17, 0.72, (0.25, 0.72), 0.55, 0.33),
            CarKind::Hatchback => (3.9, 1.72, 0.16, 0.72, (0.08, 0.68), 0.62, 0.31),
            CarKind::Suv => (4.7, 1.9, 0.26, 0.92, (0.10, 0.72), 0.72, 0.40),
            CarKind::Pickup => (5.3, 1.95, 0.28, 0.90, (0.42, 0.70), 0.70, 0.41),
            CarKind::Sports => (4.4, 1.9, 0.12, 0.58, (0.28, 0.62), 0.42, 0.34),
            CarKind::Van => (4.9, 1.95, 0.20, 1.05, (0.03, 0.86), 0.85, 0.35),
            CarKind::Wagon => (4.8, 1.82, 0.17, 0.74, (0.06, 0.72), 0.60, 0.33),
        };
        let mut vary = |x: f32| x * rng.gen_range(0.9..1.1);
        let (length, width, clearance, body_height, cabin_height, wheel_radius) =
            (vary(l), vary(w), vary(c), vary(bh), vary(ch), vary(wr));
        let shift = rng.gen_range(-0.03..0.03);
        let paint = Vec3::from(PAINTS[rng.gen_range(0..PAINTS.len())]) * rng.gen_range(0.85..1.1);
        CarSpec {
            kind,
            length,
            width,
            clearance,
            body_height,
            cabin: (cab.0 + shift, cab.1 + shift),
            cabin_height,
            wheel_radius,
            paint: paint.min(Vec3::ONE),
            glossy: rng.gen_bool(0.7),
        }
    }

    /// Builds the mesh, normalised (unit bounding-box diagonal, centred).
    pub fn build(&self, name: &str) -> Mesh {
        let mut mesh = Mesh { name: name.into(), ..Default::default() };
        let paint = if self.glossy {
            Material::glossy("paint", self.paint, 0.5, 40.0)
        } else {
            Material::diffuse("paint", self.paint)
        };
        mesh.materials = vec![
            paint,
            Material::glossy("glass", Vec3::new(0.06, 0.08, 0.11), 0.8, 80.0),
            Material::diffuse("tyre", Vec3::splat(0.04)),
            Material::diffuse("hub", Vec3::splat(0.6)),
            Material::diffuse("headlight", Vec3::new(1.0, 0.95, 0.75)),
            Material::diffuse("taillight", Vec3::new(0.8, 0.05, 0.05)),
        ];
        self.add_body(&mut mesh);
        self.add_cabin(&mut mesh);
        self.add_wheels(&mut mesh);
        self.add_lights(&mut mesh);
        mesh.front_z_to_x();
        mesh.normalize();
        mesh
    }

    /// The body (a convex side profile extruded across the width) and a pickup's bed walls.
    fn add_body(&self, mesh: &mut Mesh) {
        let (l, w, c, h) = (self.length, self.width, self.clearance, self.body_height);
        let z = |f: f32| -0.5 * l + f * l;
        let nose = if self.kind == CarKind::Van { 0.55 } else { 0.35 };
        // Body side profile (z, y), convex, counter-clockwise seen from +x.
        let body = [
            Vec2::new(z(0.0), c + 0.15 * h),
            Vec2::new(z(0.03), c),
            Vec2::new(z(0.97), c),
            Vec2::new(z(1.0), c + 0.2 * h),
            Vec2::new(z(1.0), c + nose * h + 0.25 * h),
            Vec2::new(z(0.93), c + h),
            Vec2::new(z(0.02), c + h),
        ];
        add_part(mesh, extrude(&body, w, 0));
        if self.kind == CarKind::Pickup {
            // The bed's side walls behind the cabin.
            for side in [-1.0f32, 1.0] {
                let x0 = side * (0.5 * w - 0.06);
                let (lo, hi) = (
                    Vec3::new(x0.min(x0 + side * 0.06), c + h, z(0.02)),
                    Vec3::new(x0.max(x0 + side * 0.06), c + h + 0.25, z(self.cabin.0)),
                );
                add_part(mesh, box_mesh(lo, hi, 0));
            }
        }
    }

    /// The glass cabin, slanted front and rear, with a roof slab in paint.
    fn add_cabin(&self, mesh: &mut Mesh) {
        let (l, w, c, h) = (self.length, self.width, self.clearance, self.body_height);
        let z = |f: f32| -0.5 * l + f * l;
        // Cabin: glass, slanted front and rear, with a roof slab in paint.
        let (c0, c1) = self.cabin;
        let ch = self.cabin_height;
        let top = c + h + ch;
        let rake_front = if self.kind == CarKind::Van { 0.04 } else { 0.12 };
        let cabin = [
            Vec2::new(z(c0), c + h),
            Vec2::new(z(c1), c + h),
            Vec2::new(z(c1 - rake_front), top),
            Vec2::new(z(c0 + 0.06), top),
        ];
        add_part(mesh, extrude(&cabin, 0.86 * w, 1));
        let roof = [
            Vec2::new(z(c0 + 0.05), top - 0.05),
            Vec2::new(z(c1 - rake_front + 0.005), top - 0.05),
            Vec2::new(z(c1 - rake_front), top + 0.02),
            Vec2::new(z(c0 + 0.06), top + 0.02),
        ];
        add_part(mesh, extrude(&roof, 0.88 * w, 0));
    }

    /// Wheels on axis x at 18 % and 82 % of the length: tyres and hubs.
    fn add_wheels(&self, mesh: &mut Mesh) {
        let (l, w) = (self.length, self.width);
        let z = |f: f32| -0.5 * l + f * l;
        // Wheels on axis x, at 18 % and 82 % of the length.
        let r = self.wheel_radius;
        let tyre_w = 0.22 * w;
        for zf in [0.18, 0.82] {
            for side in [-1.0f32, 1.0] {
                let xc = side * (0.5 * w - 0.45 * tyre_w);
                add_part(mesh, cylinder_x(Vec3::new(xc, r, z(zf)), r, tyre_w, 24, 2));
                add_part(mesh, cylinder_x(Vec3::new(xc + side * 0.5 * tyre_w, r, z(zf)), 0.55 * r, 0.02, 16, 3));
            }
        }
    }

    /// Head lights at the front (+z), tail lights at the rear.
    fn add_lights(&self, mesh: &mut Mesh) {
        let (l, w, c, h) = (self.length, self.width, self.clearance, self.body_height);
        let z = |f: f32| -0.5 * l + f * l;
        let nose = if self.kind == CarKind::Van { 0.55 } else { 0.35 };
        // Head lights at the front (+z), tail lights at the rear.
        for side in [-1.0f32, 1.0] {
            let (xa, xb) = (side * 0.42 * w, side * 0.25 * w);
            let (x0, x1) = (xa.min(xb), xa.max(xb));
            let y = c + (nose + 0.1) * h;
            add_part(mesh, box_mesh(Vec3::new(x0, y, z(1.0) - 0.02), Vec3::new(x1, y + 0.12, z(1.0) + 0.015), 4));
            add_part(
                mesh,
                box_mesh(Vec3::new(x0, c + 0.6 * h, z(0.0) - 0.015), Vec3::new(x1, c + 0.75 * h, z(0.0) + 0.02), 5),
            );
        }
    }
}

/// The kind of the `index`-th car of any fleet (kinds cycle).
pub fn kind_of(index: usize) -> CarKind {
    CarKind::ALL[index % CarKind::ALL.len()]
}

/// The `index`-th car of a seeded fleet: kinds cycle, everything else is random.
pub fn car(seed: u64, index: usize) -> (CarSpec, Mesh) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let kind = kind_of(index);
    let spec = CarSpec::random(kind, &mut rng);
    let mesh = spec.build(&format!("car{index:04}-{}", kind.name()));
    (spec, mesh)
}

/// An axis-aligned box (12 triangles) with material `m`.
pub fn box_mesh(lo: Vec3, hi: Vec3, m: u32) -> Mesh {
    let profile = [Vec2::new(lo.z, lo.y), Vec2::new(hi.z, lo.y), Vec2::new(hi.z, hi.y), Vec2::new(lo.z, hi.y)];
    let mut mesh = extrude(&profile, hi.x - lo.x, m);
    let dx = 0.5 * (lo.x + hi.x);
    mesh.positions.iter_mut().for_each(|p| p.x += dx);
    mesh
}

/// A convex (z, y) polygon extruded over x ∈ [−w/2, w/2], with caps.
fn extrude(profile: &[Vec2], w: f32, m: u32) -> Mesh {
    let n = profile.len() as u32;
    let mut positions = Vec::with_capacity(2 * profile.len());
    for x in [-0.5 * w, 0.5 * w] {
        positions.extend(profile.iter().map(|p| Vec3::new(x, p.y, p.x)));
    }
    let mut triangles = Vec::new();
    for i in 0..n {
        let j = (i + 1) % n;
        triangles.push([i, j, n + j]);
        triangles.push([i, n + j, n + i]);
    }
    for i in 1..n - 1 {
        triangles.push([0, i + 1, i]);
        triangles.push([n, n + i, n + i + 1]);
    }
    single_material(positions, triangles, m)
}

/// A closed cylinder along x centred at `c`.
fn cylinder_x(c: Vec3, r: f32, w: f32, segments: u32, m: u32) -> Mesh {
    let ring: Vec<Vec2> = (0..segments)
        .map(|k| {
            let a = std::f32::consts::TAU * k as f32 / segments as f32;
            Vec2::new(c.z + r * a.cos(), c.y + r * a.sin())
        })
        .collect();
    let mut mesh = extrude(&ring, w, m);
    mesh.positions.iter_mut().for_each(|p| p.x += c.x);
    mesh
}

/// Adds a part's geometry to a car, keeping its material index as an index
/// into the car's palette.
fn add_part(car: &mut Mesh, part: Mesh) {
    let v0 = car.positions.len() as u32;
    car.positions.extend(part.positions);
    car.triangles.extend(part.triangles.iter().map(|t| t.map(|i| i + v0)));
    car.triangle_material.extend(part.triangle_material);
}

/// A part on its own: placeholder materials so it is a valid mesh by itself.
fn single_material(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>, m: u32) -> Mesh {
    let k = triangles.len();
    let materials = vec![Material::diffuse("part", Vec3::ONE); m as usize + 1];
    Mesh { name: "part".into(), positions, triangles, triangle_material: vec![m; k], materials, ..Default::default() }
}

//! Small CPU ray-caster used to show the simulated robot: it turns a list of primitive shapes
//! (spheres, capsules, oriented boxes) over an optional checkered ground into an RGB image,
//! draws text captions with a built-in 5x7 font, and writes image sequences as animated GIFs.
//!
//! Everything is analytic (exact ray/shape intersection, one directional sun with hard shadows),
//! so it needs no GPU and no assets. World frame: Z up, metres.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector3};

/// Hits closer than this along a ray are ignored, so a ray does not hit the surface it leaves.
const T_MIN: f32 = 1e-4;
/// Shadow rays start this far off the surface along its normal to avoid self-shadowing acne.
const SHADOW_BIAS: f32 = 1e-3;
/// Edge length of one ground checker square.
const CHECKER_SIZE: f32 = 0.5;
/// Distance at which fog has mostly replaced the scene with the horizon colour.
const FOG_DISTANCE: f32 = 25.0;
/// Light that reaches surfaces the sun does not: keeps shadowed sides readable.
const AMBIENT: f32 = 0.38;

const SKY_ZENITH: [f32; 3] = [0.30, 0.50, 0.82];
const SKY_HORIZON: [f32; 3] = [0.80, 0.87, 0.95];
const BELOW_HORIZON: [f32; 3] = [0.50, 0.52, 0.55];
const GROUND_LIGHT: [f32; 3] = [0.82, 0.80, 0.76];
const GROUND_DARK: [f32; 3] = [0.55, 0.55, 0.53];

/// Failures of image size checks and GIF output.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("GIF size {width}x{height} is invalid: each side must be 1..=65535 pixels")]
    InvalidSize { width: u32, height: u32 },
    #[error("frame rate {0} fps is invalid: it must be finite and within 0.1..=100")]
    InvalidFps(f32),
    #[error(
        "frame is {width}x{height} with {len} RGB bytes, but the GIF is \
         {expected_width}x{expected_height} (needs {expected_len} bytes)"
    )]
    FrameMismatch {
        width: u32,
        height: u32,
        len: usize,
        expected_width: u32,
        expected_height: u32,
        expected_len: usize,
    },
    #[error("cannot create GIF file {path}: {source}")]
    Create {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    #[error("GIF has no frames; push at least one image before finish")]
    NoFrames,
    #[error("GIF writer stopped after an earlier error")]
    Failed,
    #[error("writing GIF failed: {0}")]
    Io(#[from] io::Error),
    #[error("encoding GIF failed: {0}")]
    Encode(#[from] gif::EncodingError),
}

/// A half-line with a unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    origin: Point3<f32>,
    dir: Vector3<f32>,
}

impl Ray {
    /// Normalises `dir`; `None` when it is zero or not finite, since such a ray has no direction.
    pub fn new(origin: Point3<f32>, dir: Vector3<f32>) -> Option<Self> {
        let len = dir.norm();
        (len.is_finite() && len > 1e-12).then(|| Ray {
            origin,
            dir: dir / len,
        })
    }

    pub fn origin(&self) -> Point3<f32> {
        self.origin
    }

    pub fn dir(&self) -> Vector3<f32> {
        self.dir
    }

    pub fn at(&self, t: f32) -> Point3<f32> {
        self.origin + self.dir * t
    }
}

/// The nearest surface crossing along a ray: distance and outward unit normal there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub normal: Vector3<f32>,
}

/// Solid primitives in world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Sphere {
        center: Point3<f32>,
        radius: f32,
    },
    /// The segment `a`-`b` swept by `radius`.
    Capsule {
        a: Point3<f32>,
        b: Point3<f32>,
        radius: f32,
    },
    /// An oriented box centred at `pose.translation`.
    Cuboid {
        pose: Isometry3<f32>,
        half_extents: Vector3<f32>,
    },
}

impl Shape {
    /// Nearest surface crossing beyond `T_MIN`; from inside a solid that is the exit point.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        match *self {
            Shape::Sphere { center, radius } => intersect_sphere(ray, center, radius),
            Shape::Capsule { a, b, radius } => intersect_capsule(ray, a, b, radius),
            Shape::Cuboid { pose, half_extents } => intersect_cuboid(ray, &pose, &half_extents),
        }
    }

    /// Centre and radius of a sphere enclosing the shape, for cheap rejection of missed rays.
    pub fn bounding_sphere(&self) -> (Point3<f32>, f32) {
        match *self {
            Shape::Sphere { center, radius } => (center, radius.abs()),
            Shape::Capsule { a, b, radius } => (
                nalgebra::center(&a, &b),
                (b - a).norm() * 0.5 + radius.abs(),
            ),
            Shape::Cuboid { pose, half_extents } => (
                Point3::from(pose.translation.vector),
                half_extents.abs().norm(),
            ),
        }
    }
}

/// Both ray parameters where the ray's line crosses a sphere, nearest first.
fn sphere_roots(ray: &Ray, center: Point3<f32>, radius: f32) -> Option<(f32, f32)> {
    let oc = ray.origin - center;
    let b = oc.dot(&ray.dir);
    let c = oc.norm_squared() - radius * radius;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some((-b - s, -b + s))
}

fn intersect_sphere(ray: &Ray, center: Point3<f32>, radius: f32) -> Option<Hit> {
    let (t0, t1) = sphere_roots(ray, center, radius)?;
    let t = [t0, t1].into_iter().find(|&t| t > T_MIN)?;
    let normal = (ray.at(t) - center) / radius.abs().max(1e-12);
    Some(Hit { t, normal })
}

/// Union of a finite cylinder and two end spheres. Each candidate is kept only where it lies on
/// the capsule's outer boundary, so rays starting inside still report the true exit.
fn intersect_capsule(ray: &Ray, a: Point3<f32>, b: Point3<f32>, radius: f32) -> Option<Hit> {
    let ab = b - a;
    let len = ab.norm();
    if len < 1e-6 {
        return intersect_sphere(ray, a, radius);
    }
    let axis = ab / len;
    let oa = ray.origin - a;
    let (d_ax, o_ax) = (ray.dir.dot(&axis), oa.dot(&axis));
    let along = |t: f32| o_ax + t * d_ax;
    let mut best = f32::INFINITY;

    let dp = ray.dir - axis * d_ax;
    let op = oa - axis * o_ax;
    let qa = dp.norm_squared();
    if qa > 1e-12 {
        let qb = op.dot(&dp);
        let disc = qb * qb - qa * (op.norm_squared() - radius * radius);
        if disc >= 0.0 {
            let s = disc.sqrt();
            for t in [(-qb - s) / qa, (-qb + s) / qa] {
                if t > T_MIN && t < best && (0.0..=len).contains(&along(t)) {
                    best = t;
                }
            }
        }
    }
    for (center, start_cap) in [(a, true), (b, false)] {
        if let Some((t0, t1)) = sphere_roots(ray, center, radius) {
            for t in [t0, t1] {
                let on_cap = if start_cap {
                    along(t) <= 0.0
                } else {
                    along(t) >= len
                };
                if t > T_MIN && t < best && on_cap {
                    best = t;
                }
            }
        }
    }
    if !best.is_finite() {
        return None;
    }
    let p = ray.at(best);
    let closest = a + axis * (p - a).dot(&axis).clamp(0.0, len);
    let out = p - closest;
    Some(Hit {
        t: best,
        normal: out / out.norm().max(1e-12),
    })
}

/// Slab test in the box's own frame.
fn intersect_cuboid(ray: &Ray, pose: &Isometry3<f32>, half: &Vector3<f32>) -> Option<Hit> {
    let o = pose.inverse_transform_point(&ray.origin);
    let d = pose.inverse_transform_vector(&ray.dir);
    let (mut t_near, mut near_axis) = (f32::NEG_INFINITY, (0, 0.0));
    let (mut t_far, mut far_axis) = (f32::INFINITY, (0, 0.0));
    for i in 0..3 {
        let h = half[i].abs();
        if d[i].abs() < 1e-12 {
            if o[i].abs() > h {
                return None;
            }
            continue;
        }
        let sign = d[i].signum();
        let (t0, t1) = ((-sign * h - o[i]) / d[i], (sign * h - o[i]) / d[i]);
        if t0 > t_near {
            t_near = t0;
            near_axis = (i, -sign);
        }
        if t1 < t_far {
            t_far = t1;
            far_axis = (i, sign);
        }
    }
    if t_near > t_far || t_far <= T_MIN {
        return None;
    }
    let (t, (axis, sign)) = if t_near > T_MIN {
        (t_near, near_axis)
    } else {
        (t_far, far_axis)
    };
    let mut n = Vector3::zeros();
    n[axis] = sign;
    Some(Hit {
        t,
        normal: pose.rotation * n,
    })
}

/// Distance to the horizontal plane `z = height`, if the ray crosses it ahead.
fn intersect_ground(ray: &Ray, height: f32) -> Option<f32> {
    if ray.dir.z.abs() < 1e-9 {
        return None;
    }
    let t = (height - ray.origin.z) / ray.dir.z;
    (t > T_MIN).then_some(t)
}

/// A shape with its colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub shape: Shape,
    pub color: [u8; 3],
}

/// What to draw: shapes, and the height of an infinite checkered ground plane if any.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scene {
    pub items: Vec<Item>,
    pub ground: Option<f32>,
}

/// A pinhole camera; `fov_y_deg` is the vertical field of view, clamped to 1..=179 degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub eye: Point3<f32>,
    pub target: Point3<f32>,
    pub fov_y_deg: f32,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    pub const DEFAULT_FOV_Y_DEG: f32 = 45.0;

    /// Looks at `target` from `distance` away; azimuth is measured from +X towards +Y and
    /// elevation up from the horizontal, both in degrees.
    pub fn following(
        target: Point3<f32>,
        distance: f32,
        azimuth_deg: f32,
        elevation_deg: f32,
        width: u32,
        height: u32,
    ) -> Self {
        let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        let offset = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * distance;
        Camera {
            eye: target + offset,
            target,
            fov_y_deg: Self::DEFAULT_FOV_Y_DEG,
            width,
            height,
        }
    }

    /// The ray through image point (`px`, `py`) in pixels from the top-left corner; pixel
    /// centres sit at half-integers.
    pub fn ray(&self, px: f32, py: f32) -> Option<Ray> {
        Projection::new(self).ray(px, py)
    }

    /// Pixel coordinates of a world point, the inverse of [`Camera::ray`]; `None` for points
    /// behind the camera. Useful for placing labels next to objects.
    pub fn project(&self, point: Point3<f32>) -> Option<(f32, f32)> {
        Projection::new(self).project(point)
    }
}

/// Camera basis and scale precomputed once per image.
struct Projection {
    eye: Point3<f32>,
    forward: Vector3<f32>,
    right: Vector3<f32>,
    up: Vector3<f32>,
    tan_half: f32,
    aspect: f32,
    width: f32,
    height: f32,
}

impl Projection {
    fn new(camera: &Camera) -> Self {
        let forward = (camera.target - camera.eye)
            .try_normalize(1e-9)
            .unwrap_or_else(Vector3::x);
        // Looking straight up or down leaves "right" free; any horizontal axis will do.
        let right = forward
            .cross(&Vector3::z())
            .try_normalize(1e-6)
            .unwrap_or_else(Vector3::x);
        let up = right.cross(&forward);
        let (width, height) = (camera.width.max(1) as f32, camera.height.max(1) as f32);
        Projection {
            eye: camera.eye,
            forward,
            right,
            up,
            tan_half: (camera.fov_y_deg.clamp(1.0, 179.0).to_radians() * 0.5).tan(),
            aspect: width / height,
            width,
            height,
        }
    }

    fn ray(&self, px: f32, py: f32) -> Option<Ray> {
        let x = (2.0 * px / self.width - 1.0) * self.tan_half * self.aspect;
        let y = (1.0 - 2.0 * py / self.height) * self.tan_half;
        Ray::new(self.eye, self.forward + self.right * x + self.up * y)
    }

    fn project(&self, point: Point3<f32>) -> Option<(f32, f32)> {
        let v = point - self.eye;
        let depth = v.dot(&self.forward);
        if depth <= 1e-6 {
            return None;
        }
        let x = v.dot(&self.right) / (depth * self.tan_half * self.aspect);
        let y = v.dot(&self.up) / (depth * self.tan_half);
        Some(((x + 1.0) * 0.5 * self.width, (1.0 - y) * 0.5 * self.height))
    }

    /// Angle subtended by one pixel at the image centre, for filtering the ground texture.
    fn pixel_angle(&self) -> f32 {
        2.0 * self.tan_half / self.height
    }
}

/// An 8-bit RGB image, rows top to bottom, `rgb.len() == width * height * 3`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Image {
            width,
            height,
            rgb: vec![0; width as usize * height as usize * 3],
        }
    }

    fn offset(&self, x: u32, y: u32) -> Option<usize> {
        let i = (y as usize * self.width as usize + x as usize) * 3;
        (x < self.width && y < self.height && i + 3 <= self.rgb.len()).then_some(i)
    }

    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        let i = self.offset(x, y)?;
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    /// Ignores points outside the image, so callers can clip by drawing.
    pub fn set_pixel(&mut self, x: u32, y: u32, color: [u8; 3]) {
        if let Some(i) = self.offset(x, y) {
            self.rgb[i..i + 3].copy_from_slice(&color);
        }
    }
}

/// Renders one image, one ray per pixel.
pub fn render(scene: &Scene, camera: &Camera) -> Image {
    render_antialiased(scene, camera, 1)
}

/// Renders with `factor` x `factor` rays per pixel averaged (clamped to 1..=8), to smooth
/// jagged edges; costs about `factor`² as much as [`render`].
pub fn render_antialiased(scene: &Scene, camera: &Camera, factor: u32) -> Image {
    let factor = factor.clamp(1, 8);
    let tracer = Tracer::new(scene, camera);
    let mut image = Image::new(camera.width, camera.height);
    let step = 1.0 / factor as f32;
    let weight = step * step;
    let mut candidates = Vec::with_capacity(tracer.items.len());
    for y in 0..camera.height {
        tracer.row_candidates(y as f32, y as f32 + 1.0, &mut candidates);
        for x in 0..camera.width {
            let mut sum = Vector3::zeros();
            for sy in 0..factor {
                for sx in 0..factor {
                    let px = x as f32 + (sx as f32 + 0.5) * step;
                    let py = y as f32 + (sy as f32 + 0.5) * step;
                    sum += tracer.pixel(px, py, &candidates);
                }
            }
            image.set_pixel(x, y, to_rgb8(sum * weight));
        }
    }
    image
}

fn to_rgb8(c: Vector3<f32>) -> [u8; 3] {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8).into()
}

fn color_of(c: [f32; 3]) -> Vector3<f32> {
    Vector3::from(c)
}

/// An item prepared for tracing: bounding sphere, image-space bounds and colour as floats.
struct Prepared<'a> {
    shape: &'a Shape,
    center: Point3<f32>,
    radius: f32,
    color: Vector3<f32>,
    /// Pixel rectangle `[x0, y0, x1, y1]` outside which no camera ray can hit the item.
    screen: [f32; 4],
}

impl Prepared<'_> {
    /// False only when the ray cannot reach the bounding sphere closer than `max_t`.
    fn may_hit(&self, ray: &Ray, max_t: f32) -> bool {
        let oc = ray.origin - self.center;
        let b = oc.dot(&ray.dir);
        let c = oc.norm_squared() - self.radius * self.radius;
        if c > 0.0 && b > 0.0 {
            return false;
        }
        let disc = b * b - c;
        disc >= 0.0 && -b - disc.sqrt() < max_t
    }
}

/// Conservative pixel bounds of a sphere: the projected corners of its bounding cube, or the
/// whole plane when part of the cube is behind the camera.
fn screen_bounds(projection: &Projection, center: Point3<f32>, radius: f32) -> [f32; 4] {
    let everywhere = [
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::INFINITY,
    ];
    let mut bounds = [
        f32::INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
    ];
    for corner in 0..8 {
        let sign = |bit: i32| {
            if corner >> bit & 1 == 1 {
                radius
            } else {
                -radius
            }
        };
        let p = center + Vector3::new(sign(0), sign(1), sign(2));
        let Some((x, y)) = projection.project(p) else {
            return everywhere;
        };
        bounds = [
            bounds[0].min(x),
            bounds[1].min(y),
            bounds[2].max(x),
            bounds[3].max(y),
        ];
    }
    // One pixel of slack absorbs rounding in the projection.
    [
        bounds[0] - 1.0,
        bounds[1] - 1.0,
        bounds[2] + 1.0,
        bounds[3] + 1.0,
    ]
}

/// Items binned by where they fall when seen along the sun, so a shadow ray only tests the
/// few items whose sun-facing silhouette covers its start point.
struct ShadowGrid {
    u: Vector3<f32>,
    v: Vector3<f32>,
    min: [f32; 2],
    cell: f32,
    size: [usize; 2],
    cells: Vec<Vec<usize>>,
}

impl ShadowGrid {
    /// Cells along the longer side of the items' sun-projected extent.
    const RESOLUTION: f32 = 32.0;

    fn new(items: &[Prepared], sun: Vector3<f32>) -> Self {
        let u = sun
            .cross(&Vector3::x())
            .try_normalize(1e-6)
            .unwrap_or_else(|| sun.cross(&Vector3::y()).normalize());
        let v = sun.cross(&u);
        let discs: Vec<[f32; 3]> = items
            .iter()
            .map(|it| {
                [
                    it.center.coords.dot(&u),
                    it.center.coords.dot(&v),
                    it.radius,
                ]
            })
            .collect();
        let mut min = [f32::INFINITY; 2];
        let mut max = [f32::NEG_INFINITY; 2];
        for d in &discs {
            for axis in 0..2 {
                min[axis] = min[axis].min(d[axis] - d[2]);
                max[axis] = max[axis].max(d[axis] + d[2]);
            }
        }
        let extent = (max[0] - min[0]).max(max[1] - min[1]);
        let finite = extent.is_finite() && min.iter().chain(&max).all(|m| m.is_finite());
        if discs.is_empty() || !finite {
            // No items, or unbounded ones: one cell holding everything.
            return ShadowGrid {
                u,
                v,
                min: [f32::NEG_INFINITY; 2],
                cell: f32::INFINITY,
                size: [1, 1],
                cells: vec![(0..items.len()).collect()],
            };
        }
        let cell = (extent / Self::RESOLUTION).max(1e-3);
        let size = [0, 1].map(|a| (((max[a] - min[a]) / cell).ceil() as usize).clamp(1, 64));
        let mut cells = vec![Vec::new(); size[0] * size[1]];
        let to_cell = |value: f32, axis: usize| {
            (((value - min[axis]) / cell).floor().max(0.0) as usize).min(size[axis] - 1)
        };
        for (index, d) in discs.iter().enumerate() {
            for cy in to_cell(d[1] - d[2], 1)..=to_cell(d[1] + d[2], 1) {
                for cx in to_cell(d[0] - d[2], 0)..=to_cell(d[0] + d[2], 0) {
                    cells[cy * size[0] + cx].push(index);
                }
            }
        }
        ShadowGrid {
            u,
            v,
            min,
            cell,
            size,
            cells,
        }
    }

    /// Items that a ray from `p` towards the sun might hit.
    fn candidates(&self, p: Point3<f32>) -> &[usize] {
        if self.size == [1, 1] && !self.cell.is_finite() {
            return &self.cells[0];
        }
        let coord = [p.coords.dot(&self.u), p.coords.dot(&self.v)];
        let mut index = [0; 2];
        for axis in 0..2 {
            let c = ((coord[axis] - self.min[axis]) / self.cell).floor();
            if !(c >= 0.0 && c < self.size[axis] as f32) {
                return &[];
            }
            index[axis] = c as usize;
        }
        &self.cells[index[1] * self.size[0] + index[0]]
    }
}

/// Scene and camera state shared by all pixels of one image.
struct Tracer<'a> {
    items: Vec<Prepared<'a>>,
    ground: Option<f32>,
    projection: Projection,
    sun: Vector3<f32>,
    shadows: ShadowGrid,
}

impl<'a> Tracer<'a> {
    fn new(scene: &'a Scene, camera: &Camera) -> Self {
        let projection = Projection::new(camera);
        let items: Vec<Prepared> = scene
            .items
            .iter()
            .map(|item| {
                let (center, radius) = item.shape.bounding_sphere();
                Prepared {
                    shape: &item.shape,
                    center,
                    radius,
                    color: Vector3::from(item.color).map(|c| c as f32 / 255.0),
                    screen: screen_bounds(&projection, center, radius),
                }
            })
            .collect();
        let sun = sun_direction();
        Tracer {
            shadows: ShadowGrid::new(&items, sun),
            items,
            ground: scene.ground,
            projection,
            sun,
        }
    }

    /// Indices of items whose image rectangle overlaps rows `y0..y1`.
    fn row_candidates(&self, y0: f32, y1: f32, out: &mut Vec<usize>) {
        out.clear();
        out.extend((0..self.items.len()).filter(|&i| {
            let s = &self.items[i].screen;
            s[1] <= y1 && s[3] >= y0
        }));
    }

    /// Colour seen through image point (`px`, `py`); `candidates` must include every item whose
    /// screen rectangle contains that point.
    fn pixel(&self, px: f32, py: f32, candidates: &[usize]) -> Vector3<f32> {
        let Some(ray) = self.projection.ray(px, py) else {
            return color_of(BELOW_HORIZON);
        };
        let mut best: Option<(Hit, &Prepared)> = None;
        let mut best_t = f32::INFINITY;
        for &i in candidates {
            let item = &self.items[i];
            let s = &item.screen;
            if px < s[0] || px > s[2] || !item.may_hit(&ray, best_t) {
                continue;
            }
            if let Some(hit) = item.shape.intersect(&ray) {
                if hit.t < best_t {
                    best_t = hit.t;
                    best = Some((hit, item));
                }
            }
        }
        let ground = self
            .ground
            .and_then(|z| intersect_ground(&ray, z))
            .filter(|&t| t < best_t);
        if let Some(t) = ground {
            return self.shade_ground(&ray, t);
        }
        match best {
            Some((hit, item)) => self.shade_object(&ray, &hit, item.color),
            None => sky(ray.dir),
        }
    }

    fn shade_object(&self, ray: &Ray, hit: &Hit, color: Vector3<f32>) -> Vector3<f32> {
        let p = ray.at(hit.t);
        let lit = self.direct_light(p, hit.normal);
        // Sky light from above is brighter than bounce light from below.
        let ambient = AMBIENT * (0.8 + 0.2 * hit.normal.z);
        let shaded = color * (ambient + (1.0 - AMBIENT) * lit);
        fog(shaded, hit.t)
    }

    fn shade_ground(&self, ray: &Ray, t: f32) -> Vector3<f32> {
        let p = ray.at(t);
        let footprint = t * self.projection.pixel_angle();
        let mix = checker(p.x, p.y, ray.dir, footprint);
        let base = color_of(GROUND_DARK).lerp(&color_of(GROUND_LIGHT), mix);
        let lit = self.direct_light(p, Vector3::z());
        fog(base * (AMBIENT + (1.0 - AMBIENT) * lit), t)
    }

    /// Sun contribution at `p`: Lambert term, zero where another shape blocks the sun.
    fn direct_light(&self, p: Point3<f32>, normal: Vector3<f32>) -> f32 {
        let lambert = normal.dot(&self.sun);
        if lambert <= 0.0 {
            return 0.0;
        }
        let start = p + normal * SHADOW_BIAS;
        let candidates = self.shadows.candidates(start);
        if candidates.is_empty() {
            return lambert;
        }
        let Some(shadow_ray) = Ray::new(start, self.sun) else {
            return lambert;
        };
        let blocked = candidates.iter().any(|&i| {
            let item = &self.items[i];
            item.may_hit(&shadow_ray, f32::INFINITY) && item.shape.intersect(&shadow_ray).is_some()
        });
        if blocked {
            0.0
        } else {
            lambert
        }
    }
}

/// Unit vector towards the sun: high, so shadows fall close under objects and show contact.
fn sun_direction() -> Vector3<f32> {
    Vector3::new(0.35, 0.25, 0.9).normalize()
}

/// Sky gradient from horizon haze to a deeper blue overhead; a neutral haze below the horizon.
fn sky(dir: Vector3<f32>) -> Vector3<f32> {
    if dir.z < 0.0 {
        let k = (-dir.z * 4.0).min(1.0);
        return color_of(SKY_HORIZON).lerp(&color_of(BELOW_HORIZON), k);
    }
    color_of(SKY_HORIZON).lerp(&color_of(SKY_ZENITH), dir.z.sqrt())
}

/// Fades far surfaces into the horizon colour so the ground meets the sky without a seam.
fn fog(color: Vector3<f32>, distance: f32) -> Vector3<f32> {
    let d = distance / FOG_DISTANCE;
    color.lerp(&color_of(SKY_HORIZON), 1.0 - (-d * d).exp())
}

/// Box-filtered checkerboard: 0 on dark squares, 1 on light ones, tending to 0.5 where a pixel
/// covers many squares, which removes the moiré a point-sampled checker shows far away.
fn checker(x: f32, y: f32, dir: Vector3<f32>, footprint: f32) -> f32 {
    // The pixel's footprint on the ground is stretched along the horizontal view direction.
    let stretch = footprint / dir.z.abs().max(0.02);
    let horizontal = Vector3::new(dir.x, dir.y, 0.0)
        .try_normalize(1e-6)
        .unwrap_or_else(Vector3::x);
    let extent = |along: f32, across: f32| {
        ((stretch * along).powi(2) + (footprint * across).powi(2)).sqrt() / CHECKER_SIZE
    };
    let (wx, wy) = (
        extent(horizontal.x, horizontal.y),
        extent(horizontal.y, horizontal.x),
    );
    let fx = filtered_square_wave(x / CHECKER_SIZE, wx.max(1e-4));
    let fy = filtered_square_wave(y / CHECKER_SIZE, wy.max(1e-4));
    0.5 - 0.5 * fx * fy
}

/// Mean over [u - w/2, u + w/2] of a ±1 square wave with period 2 (+1 on [0, 1)).
fn filtered_square_wave(u: f32, w: f32) -> f32 {
    let tri = |v: f32| {
        let half = v * 0.5;
        (half - half.floor() - 0.5).abs()
    };
    2.0 * (tri(u - 0.5 * w) - tri(u + 0.5 * w)) / w
}

/// How [`overlay_text`] draws: glyph pixels are `scale` x `scale` squares; the optional shadow is
/// drawn one glyph pixel down and right so light text stays legible on a light sky.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TextStyle {
    pub scale: u32,
    pub color: [u8; 3],
    pub shadow: Option<[u8; 3]>,
}

impl Default for TextStyle {
    fn default() -> Self {
        TextStyle {
            scale: 1,
            color: [255, 255, 255],
            shadow: Some([0, 0, 0]),
        }
    }
}

/// Glyph cell: 5x7 pixels plus one column and one row of spacing.
const GLYPH_ADVANCE: u32 = 6;
const LINE_ADVANCE: u32 = 9;

/// Draws `text` with its top-left corner at (`x`, `y`), clipped to the image. `\n` starts a new
/// line; characters outside printable ASCII are drawn as `?`. Returns the width in pixels of the
/// longest line.
pub fn overlay_text(image: &mut Image, x: i32, y: i32, text: &str, style: &TextStyle) -> u32 {
    let scale = style.scale.max(1);
    if let Some(shadow) = style.shadow {
        draw_glyphs(
            image,
            x + scale as i32,
            y + scale as i32,
            text,
            scale,
            shadow,
        );
    }
    draw_glyphs(image, x, y, text, scale, style.color)
}

fn draw_glyphs(image: &mut Image, x: i32, y: i32, text: &str, scale: u32, color: [u8; 3]) -> u32 {
    let mut widest = 0;
    for (row, line) in text.split('\n').enumerate() {
        let top = y as i64 + (row as u32 * LINE_ADVANCE * scale) as i64;
        let mut count = 0u32;
        for (col, ch) in line.chars().enumerate() {
            let left = x as i64 + (col as u32 * GLYPH_ADVANCE * scale) as i64;
            for (gx, bits) in glyph(ch).iter().enumerate() {
                for gy in 0..7 {
                    if bits >> gy & 1 == 1 {
                        fill_square(
                            image,
                            left + gx as i64 * scale as i64,
                            top + gy * scale as i64,
                            scale,
                            color,
                        );
                    }
                }
            }
            count += 1;
        }
        // The last glyph's spacing column is not part of the text.
        widest = widest.max((count * GLYPH_ADVANCE).saturating_sub(1) * scale);
    }
    widest
}

fn fill_square(image: &mut Image, left: i64, top: i64, size: u32, color: [u8; 3]) {
    for dy in 0..size as i64 {
        for dx in 0..size as i64 {
            let (px, py) = (left + dx, top + dy);
            if (0..image.width as i64).contains(&px) && (0..image.height as i64).contains(&py) {
                image.set_pixel(px as u32, py as u32, color);
            }
        }
    }
}

/// Column bitmaps of a glyph, least significant bit at the top.
fn glyph(ch: char) -> &'static [u8; 5] {
    let code = ch as u32;
    let index = if (0x20..=0x7e).contains(&code) {
        code - 0x20
    } else {
        u32::from(b'?') - 0x20
    };
    &FONT_5X7[index as usize]
}

/// The classic 5x7 LCD font for ASCII 0x20..=0x7E.
#[rustfmt::skip]
const FONT_5X7: [[u8; 5]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00], [0x00, 0x00, 0x5F, 0x00, 0x00], [0x00, 0x07, 0x00, 0x07, 0x00],
    [0x14, 0x7F, 0x14, 0x7F, 0x14], [0x24, 0x2A, 0x7F, 0x2A, 0x12], [0x23, 0x13, 0x08, 0x64, 0x62],
    [0x36, 0x49, 0x55, 0x22, 0x50], [0x00, 0x05, 0x03, 0x00, 0x00], [0x00, 0x1C, 0x22, 0x41, 0x00],
    [0x00, 0x41, 0x22, 0x1C, 0x00], [0x08, 0x2A, 0x1C, 0x2A, 0x08], [0x08, 0x08, 0x3E, 0x08, 0x08],
    [0x00, 0x50, 0x30, 0x00, 0x00], [0x08, 0x08, 0x08, 0x08, 0x08], [0x00, 0x60, 0x60, 0x00, 0x00],
    [0x20, 0x10, 0x08, 0x04, 0x02], [0x3E, 0x51, 0x49, 0x45, 0x3E], [0x00, 0x42, 0x7F, 0x40, 0x00],
    [0x42, 0x61, 0x51, 0x49, 0x46], [0x21, 0x41, 0x45, 0x4B, 0x31], [0x18, 0x14, 0x12, 0x7F, 0x10],
    [0x27, 0x45, 0x45, 0x45, 0x39], [0x3C, 0x4A, 0x49, 0x49, 0x30], [0x01, 0x71, 0x09, 0x05, 0x03],
    [0x36, 0x49, 0x49, 0x49, 0x36], [0x06, 0x49, 0x49, 0x29, 0x1E], [0x00, 0x36, 0x36, 0x00, 0x00],
    [0x00, 0x56, 0x36, 0x00, 0x00], [0x08, 0x14, 0x22, 0x41, 0x00], [0x14, 0x14, 0x14, 0x14, 0x14],
    [0x00, 0x41, 0x22, 0x14, 0x08], [0x02, 0x01, 0x51, 0x09, 0x06], [0x32, 0x49, 0x79, 0x41, 0x3E],
    [0x7E, 0x11, 0x11, 0x11, 0x7E], [0x7F, 0x49, 0x49, 0x49, 0x36], [0x3E, 0x41, 0x41, 0x41, 0x22],
    [0x7F, 0x41, 0x41, 0x22, 0x1C], [0x7F, 0x49, 0x49, 0x49, 0x41], [0x7F, 0x09, 0x09, 0x09, 0x01],
    [0x3E, 0x41, 0x49, 0x49, 0x7A], [0x7F, 0x08, 0x08, 0x08, 0x7F], [0x00, 0x41, 0x7F, 0x41, 0x00],
    [0x20, 0x40, 0x41, 0x3F, 0x01], [0x7F, 0x08, 0x14, 0x22, 0x41], [0x7F, 0x40, 0x40, 0x40, 0x40],
    [0x7F, 0x02, 0x0C, 0x02, 0x7F], [0x7F, 0x04, 0x08, 0x10, 0x7F], [0x3E, 0x41, 0x41, 0x41, 0x3E],
    [0x7F, 0x09, 0x09, 0x09, 0x06], [0x3E, 0x41, 0x51, 0x21, 0x5E], [0x7F, 0x09, 0x19, 0x29, 0x46],
    [0x46, 0x49, 0x49, 0x49, 0x31], [0x01, 0x01, 0x7F, 0x01, 0x01], [0x3F, 0x40, 0x40, 0x40, 0x3F],
    [0x1F, 0x20, 0x40, 0x20, 0x1F], [0x3F, 0x40, 0x38, 0x40, 0x3F], [0x63, 0x14, 0x08, 0x14, 0x63],
    [0x07, 0x08, 0x70, 0x08, 0x07], [0x61, 0x51, 0x49, 0x45, 0x43], [0x00, 0x7F, 0x41, 0x41, 0x00],
    [0x02, 0x04, 0x08, 0x10, 0x20], [0x00, 0x41, 0x41, 0x7F, 0x00], [0x04, 0x02, 0x01, 0x02, 0x04],
    [0x40, 0x40, 0x40, 0x40, 0x40], [0x00, 0x01, 0x02, 0x04, 0x00], [0x20, 0x54, 0x54, 0x54, 0x78],
    [0x7F, 0x48, 0x44, 0x44, 0x38], [0x38, 0x44, 0x44, 0x44, 0x20], [0x38, 0x44, 0x44, 0x48, 0x7F],
    [0x38, 0x54, 0x54, 0x54, 0x18], [0x08, 0x7E, 0x09, 0x01, 0x02], [0x0C, 0x52, 0x52, 0x52, 0x3E],
    [0x7F, 0x08, 0x04, 0x04, 0x78], [0x00, 0x44, 0x7D, 0x40, 0x00], [0x20, 0x40, 0x44, 0x3D, 0x00],
    [0x7F, 0x10, 0x28, 0x44, 0x00], [0x00, 0x41, 0x7F, 0x40, 0x00], [0x7C, 0x04, 0x18, 0x04, 0x78],
    [0x7C, 0x08, 0x04, 0x04, 0x78], [0x38, 0x44, 0x44, 0x44, 0x38], [0x7C, 0x14, 0x14, 0x14, 0x08],
    [0x08, 0x14, 0x14, 0x18, 0x7C], [0x7C, 0x08, 0x04, 0x04, 0x08], [0x48, 0x54, 0x54, 0x54, 0x20],
    [0x04, 0x3F, 0x44, 0x40, 0x20], [0x3C, 0x40, 0x40, 0x20, 0x7C], [0x1C, 0x20, 0x40, 0x20, 0x1C],
    [0x3C, 0x40, 0x30, 0x40, 0x3C], [0x44, 0x28, 0x10, 0x28, 0x44], [0x0C, 0x50, 0x50, 0x50, 0x3C],
    [0x44, 0x64, 0x54, 0x4C, 0x44], [0x00, 0x08, 0x36, 0x41, 0x00], [0x00, 0x00, 0x7F, 0x00, 0x00],
    [0x00, 0x41, 0x36, 0x08, 0x00], [0x08, 0x04, 0x08, 0x10, 0x08],
];

/// Palette index meaning "unchanged since the previous frame".
const TRANSPARENT: u8 = 255;
/// Levels per channel of the fixed colour cube kept for colours the first frame did not show.
const CUBE_LEVELS: usize = 3;
/// Palette entries fitted to the first frame: all but the cube and the transparent index.
const ADAPTIVE_COLORS: usize = 255 - CUBE_LEVELS * CUBE_LEVELS * CUBE_LEVELS;
/// Lookup key resolution: 5 bits per channel.
const LUT_BITS: u32 = 5;
const LUT_UNSET: u16 = u16::MAX;

/// Streams images into an infinitely looping animated GIF.
///
/// All frames share one palette: colours fitted to the first frame (variance-splitting median
/// cut) plus a coarse colour cube. A shared palette does not flicker between frames and lets
/// each later frame store only the rectangle that changed, with unchanged pixels transparent,
/// which keeps animations with a mostly static view small. Keep `fps` at or below 50: many
/// viewers slow down frames shorter than 2/100 s.
pub struct GifWriter<W: Write> {
    width: u16,
    height: u16,
    fps: f32,
    frames: u32,
    pending: Option<W>,
    started: Option<Started<W>>,
    failed: bool,
}

/// Encoder state that exists once the first frame has fixed the palette.
struct Started<W: Write> {
    encoder: gif::Encoder<W>,
    palette: Palette,
    previous: Vec<u8>,
}

impl GifWriter<BufWriter<File>> {
    /// Creates (or truncates) the file at `path`.
    pub fn create(
        path: impl AsRef<Path>,
        width: u32,
        height: u32,
        fps: f32,
    ) -> Result<Self, RenderError> {
        let path = path.as_ref();
        validate_gif_params(width, height, fps)?;
        let file = File::create(path).map_err(|source| RenderError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(BufWriter::new(file), width, height, fps)
    }
}

impl<W: Write> GifWriter<W> {
    /// `width` and `height` must be 1..=65535; `fps` finite within 0.1..=100.
    pub fn new(writer: W, width: u32, height: u32, fps: f32) -> Result<Self, RenderError> {
        let (width, height) = validate_gif_params(width, height, fps)?;
        Ok(GifWriter {
            width,
            height,
            fps,
            frames: 0,
            pending: Some(writer),
            started: None,
            failed: false,
        })
    }

    /// Number of frames written so far.
    pub fn frame_count(&self) -> u32 {
        self.frames
    }

    /// Appends one frame; it must have the GIF's size.
    pub fn push(&mut self, image: &Image) -> Result<(), RenderError> {
        if self.failed {
            return Err(RenderError::Failed);
        }
        let expected_len = usize::from(self.width) * usize::from(self.height) * 3;
        if image.width != u32::from(self.width)
            || image.height != u32::from(self.height)
            || image.rgb.len() != expected_len
        {
            return Err(RenderError::FrameMismatch {
                width: image.width,
                height: image.height,
                len: image.rgb.len(),
                expected_width: self.width.into(),
                expected_height: self.height.into(),
                expected_len,
            });
        }
        let result = self.write_frame(image);
        self.failed = result.is_err();
        result
    }

    /// Writes the GIF trailer, flushes, and hands back the writer.
    pub fn finish(self) -> Result<W, RenderError> {
        if self.failed {
            return Err(RenderError::Failed);
        }
        let started = self.started.ok_or(RenderError::NoFrames)?;
        let mut writer = started.encoder.into_inner()?;
        writer.flush()?;
        Ok(writer)
    }

    fn write_frame(&mut self, image: &Image) -> Result<(), RenderError> {
        let delay = self.delay_of(self.frames);
        let (width, height) = (self.width, self.height);
        let started = match self.started.take() {
            Some(started) => started,
            None => {
                let writer = self.pending.take().ok_or(RenderError::Failed)?;
                let palette = Palette::fit(image);
                let mut encoder = gif::Encoder::new(writer, width, height, &palette.to_bytes())?;
                encoder.set_repeat(gif::Repeat::Infinite)?;
                Started {
                    encoder,
                    palette,
                    previous: Vec::new(),
                }
            }
        };
        let started = self.started.insert(started);
        let indices: Vec<u8> = image
            .rgb
            .chunks_exact(3)
            .map(|p| started.palette.index_of([p[0], p[1], p[2]]))
            .collect();
        let mut frame = changed_region(&started.previous, &indices, width, height);
        frame.delay = delay;
        started.encoder.write_frame(&frame)?;
        started.previous = indices;
        self.frames += 1;
        Ok(())
    }

    /// Delay of frame `k` in 1/100 s, rounded so the animation keeps the exact rate on average.
    fn delay_of(&self, k: u32) -> u16 {
        let at = |n: u32| (f64::from(n) * 100.0 / f64::from(self.fps)).round();
        (at(k + 1) - at(k)).clamp(1.0, f64::from(u16::MAX)) as u16
    }
}

fn validate_gif_params(width: u32, height: u32, fps: f32) -> Result<(u16, u16), RenderError> {
    if !(fps.is_finite() && (0.1..=100.0).contains(&fps)) {
        return Err(RenderError::InvalidFps(fps));
    }
    match (u16::try_from(width), u16::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(RenderError::InvalidSize { width, height }),
    }
}

/// The frame to store: everything for the first frame, else the bounding box of pixels that
/// changed with unchanged ones transparent (a single transparent pixel if nothing changed).
fn changed_region(previous: &[u8], indices: &[u8], width: u16, height: u16) -> gif::Frame<'static> {
    if previous.len() != indices.len() {
        return gif::Frame::from_indexed_pixels(width, height, indices.to_vec(), None);
    }
    let w = usize::from(width);
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, (a, b)) in previous.iter().zip(indices).enumerate() {
        if a != b {
            let (x, y) = (i % w, i / w);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 == usize::MAX {
        return gif::Frame::from_indexed_pixels(1, 1, vec![TRANSPARENT], Some(TRANSPARENT));
    }
    let mut buffer = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
    for y in y0..=y1 {
        let row = y * w;
        for x in x0..=x1 {
            let (a, b) = (previous[row + x], indices[row + x]);
            buffer.push(if a == b { TRANSPARENT } else { b });
        }
    }
    // Bounds come from a frame whose sides fit u16, so these conversions cannot truncate.
    let mut frame = gif::Frame::from_indexed_pixels(
        (x1 - x0 + 1) as u16,
        (y1 - y0 + 1) as u16,
        buffer,
        Some(TRANSPARENT),
    );
    frame.left = x0 as u16;
    frame.top = y0 as u16;
    frame
}

/// A 255-colour palette with a memoised nearest-colour lookup on 5-bit-per-channel keys.
struct Palette {
    colors: Vec<[u8; 3]>,
    lut: Vec<u16>,
}

impl Palette {
    fn fit(image: &Image) -> Self {
        let mut colors = median_cut(&image.rgb, ADAPTIVE_COLORS);
        let step = 255 / (CUBE_LEVELS - 1);
        for r in 0..CUBE_LEVELS {
            for g in 0..CUBE_LEVELS {
                for b in 0..CUBE_LEVELS {
                    colors.push([(r * step) as u8, (g * step) as u8, (b * step) as u8]);
                }
            }
        }
        Palette {
            colors,
            lut: vec![LUT_UNSET; 1 << (3 * LUT_BITS)],
        }
    }

    /// 256 RGB triples; the last slot is the transparent index and its colour is never shown.
    fn to_bytes(&self) -> Vec<u8> {
        let mut bytes: Vec<u8> = self.colors.iter().flatten().copied().collect();
        bytes.resize(256 * 3, 0);
        bytes
    }

    fn index_of(&mut self, rgb: [u8; 3]) -> u8 {
        let shift = 8 - LUT_BITS;
        let key = rgb
            .iter()
            .fold(0usize, |k, &c| (k << LUT_BITS) | usize::from(c >> shift));
        if self.lut[key] == LUT_UNSET {
            // Match the bin centre so the result does not depend on which pixel came first.
            let centre = rgb.map(|c| i32::from((c >> shift) << shift | (1 << (shift - 1))));
            self.lut[key] = nearest(&self.colors, centre) as u16;
        }
        self.lut[key] as u8
    }
}

/// Index of the closest colour, weighting green most and blue least as the eye does.
fn nearest(colors: &[[u8; 3]], rgb: [i32; 3]) -> usize {
    let distance = |c: &[u8; 3]| {
        let d = [0, 1, 2].map(|i| i32::from(c[i]) - rgb[i]);
        3 * d[0] * d[0] + 4 * d[1] * d[1] + 2 * d[2] * d[2]
    };
    colors
        .iter()
        .enumerate()
        .min_by_key(|(_, c)| distance(c))
        .map_or(0, |(i, _)| i)
}

/// Pixels sharing one 5-bit-per-channel key.
#[derive(Clone, Copy)]
struct Bin {
    key: [u8; 3],
    count: u64,
    sum: [u64; 3],
}

/// Up to `max_colors` representative colours: repeatedly splits the box of histogram bins with
/// the largest squared error at the weighted median of its widest-spread channel.
fn median_cut(rgb: &[u8], max_colors: usize) -> Vec<[u8; 3]> {
    let shift = 8 - LUT_BITS;
    let mut histogram = vec![None::<Bin>; 1 << (3 * LUT_BITS)];
    for p in rgb.chunks_exact(3) {
        let key = [p[0] >> shift, p[1] >> shift, p[2] >> shift];
        let slot = (usize::from(key[0]) << (2 * LUT_BITS))
            | (usize::from(key[1]) << LUT_BITS)
            | usize::from(key[2]);
        let bin = histogram[slot].get_or_insert(Bin {
            key,
            count: 0,
            sum: [0; 3],
        });
        bin.count += 1;
        for (sum, &channel) in bin.sum.iter_mut().zip(p) {
            *sum += u64::from(channel);
        }
    }
    let mut bins: Vec<Bin> = histogram.into_iter().flatten().collect();
    if bins.is_empty() {
        return Vec::new();
    }
    // Boxes are ranges of `bins`; each split reorders only its own range.
    let mut boxes = vec![BinBox::new(&bins, 0, bins.len())];
    while boxes.len() < max_colors {
        let Some((which, _)) = boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| b.end - b.start > 1)
            .max_by(|(_, a), (_, b)| a.error.total_cmp(&b.error))
        else {
            break;
        };
        let BinBox {
            start,
            end,
            channel,
            ..
        } = boxes[which];
        let slice = &mut bins[start..end];
        slice.sort_unstable_by_key(|b| b.key[channel]);
        let total: u64 = slice.iter().map(|b| b.count).sum();
        let mut acc = 0;
        let mut cut = slice.len() - 1;
        for (i, b) in slice.iter().enumerate() {
            acc += b.count;
            if 2 * acc >= total {
                cut = i + 1;
                break;
            }
        }
        let mid = start + cut.clamp(1, slice.len() - 1);
        boxes[which] = BinBox::new(&bins, start, mid);
        boxes.push(BinBox::new(&bins, mid, end));
    }
    boxes.iter().map(|b| b.mean).collect()
}

/// A run of histogram bins with its mean colour, squared error and widest channel.
#[derive(Clone, Copy)]
struct BinBox {
    start: usize,
    end: usize,
    mean: [u8; 3],
    error: f64,
    channel: usize,
}

impl BinBox {
    fn new(bins: &[Bin], start: usize, end: usize) -> Self {
        let slice = &bins[start..end];
        let count: u64 = slice.iter().map(|b| b.count).sum::<u64>().max(1);
        let mean =
            [0, 1, 2].map(|c| slice.iter().map(|b| b.sum[c]).sum::<u64>() as f64 / count as f64);
        let mut spread = [0.0f64; 3];
        for b in slice {
            for (c, s) in spread.iter_mut().enumerate() {
                let d = b.sum[c] as f64 / b.count as f64 - mean[c];
                *s += d * d * b.count as f64;
            }
        }
        let channel = (0..3).fold(0, |best, c| if spread[c] > spread[best] { c } else { best });
        BinBox {
            start,
            end,
            mean: mean.map(|m| m.round().clamp(0.0, 255.0) as u8),
            error: spread.iter().sum(),
            channel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::{FRAC_1_SQRT_2, FRAC_PI_4, SQRT_2};

    fn ray(origin: [f32; 3], dir: [f32; 3]) -> Ray {
        Ray::new(Point3::from(origin), Vector3::from(dir)).expect("test rays have a direction")
    }

    fn assert_hit(hit: Option<Hit>, t: f32, normal: [f32; 3]) {
        let hit = hit.unwrap_or_else(|| panic!("expected a hit at t = {t}"));
        assert!((hit.t - t).abs() < 1e-4, "t = {}, expected {t}", hit.t);
        let err = (hit.normal - Vector3::from(normal)).norm();
        assert!(err < 1e-4, "normal {:?}, expected {normal:?}", hit.normal);
    }

    fn sphere(center: [f32; 3], radius: f32) -> Shape {
        Shape::Sphere {
            center: Point3::from(center),
            radius,
        }
    }

    fn capsule() -> Shape {
        Shape::Capsule {
            a: Point3::new(0.0, -1.0, 0.0),
            b: Point3::new(0.0, 1.0, 0.0),
            radius: 0.5,
        }
    }

    fn luminance(rgb: [u8; 3]) -> f32 {
        0.3 * f32::from(rgb[0]) + 0.59 * f32::from(rgb[1]) + 0.11 * f32::from(rgb[2])
    }

    fn temp_path(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("sim-render-{}-{name}", std::process::id()))
    }

    #[test]
    fn ray_needs_a_finite_nonzero_direction() {
        assert!(Ray::new(Point3::origin(), Vector3::zeros()).is_none());
        assert!(Ray::new(Point3::origin(), Vector3::new(f32::NAN, 0.0, 1.0)).is_none());
        let r = ray([0.0; 3], [0.0, 3.0, 4.0]);
        assert!((r.dir().norm() - 1.0).abs() < 1e-6);
        assert!((r.at(5.0) - Point3::new(0.0, 3.0, 4.0)).norm() < 1e-5);
    }

    #[test]
    fn sphere_intersections() {
        let s = sphere([5.0, 0.0, 0.0], 1.0);
        assert_hit(
            s.intersect(&ray([0.0; 3], [1.0, 0.0, 0.0])),
            4.0,
            [-1.0, 0.0, 0.0],
        );
        let diag = sphere([3.0, 3.0, 0.0], 1.0);
        let h = FRAC_1_SQRT_2;
        let hit = diag.intersect(&ray([0.0; 3], [1.0, 1.0, 0.0]));
        assert_hit(hit, 3.0 * SQRT_2 - 1.0, [-h, -h, 0.0]);
        // Passes beside, and lies behind.
        assert!(s
            .intersect(&ray([0.0, 1.5, 0.0], [1.0, 0.0, 0.0]))
            .is_none());
        assert!(s.intersect(&ray([0.0; 3], [-1.0, 0.0, 0.0])).is_none());
        // From inside: the exit point.
        assert_hit(
            s.intersect(&ray([5.0, 0.0, 0.0], [0.0, 0.0, 1.0])),
            1.0,
            [0.0, 0.0, 1.0],
        );
        assert_hit(
            s.intersect(&ray([4.5, 0.0, 0.0], [1.0, 0.0, 0.0])),
            1.5,
            [1.0, 0.0, 0.0],
        );
    }

    #[test]
    fn capsule_intersections_from_outside() {
        let c = capsule();
        // Side of the cylinder.
        assert_hit(
            c.intersect(&ray([-3.0, 0.0, 0.0], [1.0, 0.0, 0.0])),
            2.5,
            [-1.0, 0.0, 0.0],
        );
        // Along the axis into the end cap at a.
        assert_hit(
            c.intersect(&ray([0.0, -5.0, 0.0], [0.0, 1.0, 0.0])),
            3.5,
            [0.0, -1.0, 0.0],
        );
        // Into the cap at b off the axis: x² + 0.3² = 0.5² gives x = -0.4.
        let hit = c.intersect(&ray([-3.0, 1.3, 0.0], [1.0, 0.0, 0.0]));
        assert_hit(hit, 2.6, [-0.8, 0.6, 0.0]);
        // Above the side, and beyond the rounded end.
        assert!(c
            .intersect(&ray([-3.0, 0.0, 0.6], [1.0, 0.0, 0.0]))
            .is_none());
        assert!(c
            .intersect(&ray([-3.0, 1.6, 0.0], [1.0, 0.0, 0.0]))
            .is_none());
        assert!(c
            .intersect(&ray([-3.0, 0.0, 0.0], [-1.0, 0.0, 0.0]))
            .is_none());
    }

    #[test]
    fn capsule_intersections_from_inside_find_the_outer_surface() {
        let c = capsule();
        assert_hit(
            c.intersect(&ray([0.0; 3], [0.0, 1.0, 0.0])),
            1.5,
            [0.0, 1.0, 0.0],
        );
        assert_hit(
            c.intersect(&ray([0.0; 3], [1.0, 0.0, 0.0])),
            0.5,
            [1.0, 0.0, 0.0],
        );
        // Starts inside the b cap sphere: its inner crossing at y = 0.5 is not the surface.
        let hit = c.intersect(&ray([0.0, 0.9, 0.0], [0.0, -1.0, 0.0]));
        assert_hit(hit, 2.4, [0.0, -1.0, 0.0]);
    }

    #[test]
    fn degenerate_capsule_is_a_sphere() {
        let p = Point3::new(2.0, 0.0, 0.0);
        let c = Shape::Capsule {
            a: p,
            b: p,
            radius: 0.5,
        };
        assert_hit(
            c.intersect(&ray([0.0; 3], [1.0, 0.0, 0.0])),
            1.5,
            [-1.0, 0.0, 0.0],
        );
    }

    #[test]
    fn cuboid_intersections() {
        let aligned = Shape::Cuboid {
            pose: Isometry3::identity(),
            half_extents: Vector3::new(1.0, 2.0, 3.0),
        };
        let hit = aligned.intersect(&ray([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0]));
        assert_hit(hit, 4.0, [-1.0, 0.0, 0.0]);
        let hit = aligned.intersect(&ray([0.0, 0.0, 10.0], [0.0, 0.0, -1.0]));
        assert_hit(hit, 7.0, [0.0, 0.0, 1.0]);
        // Parallel to the y slabs but outside them; pointing away.
        assert!(aligned
            .intersect(&ray([-5.0, 2.5, 0.0], [1.0, 0.0, 0.0]))
            .is_none());
        assert!(aligned
            .intersect(&ray([-5.0, 0.0, 0.0], [-1.0, 0.0, 0.0]))
            .is_none());
        // From inside: the exit face.
        assert_hit(
            aligned.intersect(&ray([0.0; 3], [0.0, 0.0, 1.0])),
            3.0,
            [0.0, 0.0, 1.0],
        );

        // A unit cube at x = 10 turned 45° about z: its face with normal (-1, 1)/√2 satisfies
        // (10 - x + y)/√2 = 1, so the ray along y = 0.2 meets it at x = 10.2 - √2.
        let turned = Shape::Cuboid {
            pose: Isometry3::new(Vector3::new(10.0, 0.0, 0.0), Vector3::z() * FRAC_PI_4),
            half_extents: Vector3::new(1.0, 1.0, 1.0),
        };
        let h = FRAC_1_SQRT_2;
        let hit = turned.intersect(&ray([0.0, 0.2, 0.0], [1.0, 0.0, 0.0]));
        assert_hit(hit, 10.2 - SQRT_2, [-h, h, 0.0]);
        assert!(turned
            .intersect(&ray([0.0, 1.5, 0.0], [1.0, 0.0, 0.0]))
            .is_none());
        let hit = turned.intersect(&ray([10.0, 0.0, 0.0], [h, h, 0.0]));
        assert_hit(hit, 1.0, [h, h, 0.0]);
    }

    #[test]
    fn ground_plane_intersection() {
        assert_eq!(
            intersect_ground(&ray([0.0, 0.0, 2.0], [0.0, 0.0, -1.0]), 0.5),
            Some(1.5)
        );
        assert_eq!(
            intersect_ground(&ray([0.0, 0.0, 2.0], [0.0, 0.0, 1.0]), 0.0),
            None
        );
        assert_eq!(
            intersect_ground(&ray([0.0, 0.0, 2.0], [1.0, 0.0, 0.0]), 0.0),
            None
        );
    }

    #[test]
    fn bounding_spheres_enclose_their_shapes() {
        let box_shape = Shape::Cuboid {
            pose: Isometry3::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.3, 0.2, 0.1)),
            half_extents: Vector3::new(0.5, 1.0, 2.0),
        };
        let (center, radius) = box_shape.bounding_sphere();
        assert!((center - Point3::new(1.0, 2.0, 3.0)).norm() < 1e-6);
        assert!((radius - 5.25f32.sqrt()).abs() < 1e-5);
        let (center, radius) = capsule().bounding_sphere();
        assert!(center.coords.norm() < 1e-6 && (radius - 1.5).abs() < 1e-6);
    }

    #[test]
    fn camera_following_places_the_eye_on_the_requested_bearing() {
        let target = Point3::new(1.0, 2.0, 0.5);
        let cam = Camera::following(target, 4.0, 0.0, 0.0, 64, 48);
        assert!((cam.eye - Point3::new(5.0, 2.0, 0.5)).norm() < 1e-5);
        let cam = Camera::following(target, 4.0, 90.0, 30.0, 64, 48);
        let expected = target + Vector3::new(0.0, 4.0 * 0.75f32.sqrt(), 2.0);
        assert!((cam.eye - expected).norm() < 1e-4);
        assert_eq!((cam.width, cam.height, cam.target), (64, 48, target));
    }

    #[test]
    fn project_inverts_camera_rays() {
        let cam = Camera::following(Point3::new(0.0, 0.0, 0.5), 3.0, 30.0, 25.0, 320, 240);
        let centre = cam.ray(160.0, 120.0).expect("centre ray");
        let to_target = (cam.target - cam.eye).normalize();
        assert!((centre.dir() - to_target).norm() < 1e-5);
        for (px, py) in [(0.5, 0.5), (319.5, 10.0), (100.0, 239.0)] {
            let p = cam.ray(px, py).expect("ray").at(7.0);
            let (x, y) = cam.project(p).expect("in front of the camera");
            assert!(
                (x - px).abs() < 1e-2 && (y - py).abs() < 1e-2,
                "{x},{y} vs {px},{py}"
            );
        }
        assert!(cam.project(cam.eye + (cam.eye - cam.target)).is_none());
    }

    #[test]
    fn camera_looking_straight_down_renders_the_ground() {
        let cam = Camera {
            eye: Point3::new(0.0, 0.0, 5.0),
            target: Point3::origin(),
            fov_y_deg: 40.0,
            width: 16,
            height: 12,
        };
        let centre = cam.ray(8.0, 6.0).expect("centre ray");
        assert!((centre.dir() - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-6);
        let scene = Scene {
            items: Vec::new(),
            ground: Some(0.0),
        };
        let image = render(&scene, &cam);
        // Every pixel is one of the ground's greys, none of the blue sky.
        for p in image.rgb.chunks_exact(3) {
            assert!(p[2] <= p[0] + 2, "pixel {p:?} is not ground");
        }
    }

    #[test]
    fn red_sphere_fills_the_centre_and_sky_the_corners() {
        let cam = Camera {
            eye: Point3::new(0.0, -5.0, 1.0),
            target: Point3::new(0.0, 0.0, 1.0),
            fov_y_deg: 45.0,
            width: 64,
            height: 48,
        };
        let scene = Scene {
            items: vec![Item {
                shape: sphere([0.0, 0.0, 1.0], 1.0),
                color: [220, 30, 30],
            }],
            ground: None,
        };
        let image = render(&scene, &cam);
        assert_eq!(
            (image.width, image.height, image.rgb.len()),
            (64, 48, 64 * 48 * 3)
        );
        let [r, g, b] = image.pixel(32, 24).expect("centre pixel");
        assert!(
            r > 60 && r > 3 * g && r > 3 * b,
            "centre is {:?}",
            [r, g, b]
        );
        for (x, y) in [(0, 0), (63, 0), (0, 47), (63, 47)] {
            let dir = cam.ray(x as f32 + 0.5, y as f32 + 0.5).expect("ray").dir();
            assert_eq!(image.pixel(x, y), Some(to_rgb8(sky(dir))), "corner {x},{y}");
        }
    }

    /// A sphere placed so its shadow centre lands on the middle of a checker square.
    fn shadow_scene(with_sphere: bool) -> (Scene, Point3<f32>) {
        let shadow = Point3::new(0.25, 0.25, 0.0);
        let sun = sun_direction();
        let center = shadow + sun * (1.0 / sun.z);
        let items = if with_sphere {
            vec![Item {
                shape: Shape::Sphere {
                    center,
                    radius: 0.4,
                },
                color: [40, 60, 220],
            }]
        } else {
            Vec::new()
        };
        let scene = Scene {
            items,
            ground: Some(0.0),
        };
        (scene, shadow)
    }

    #[test]
    fn shadow_darkens_the_ground_under_a_sphere() {
        let (scene, shadow) = shadow_scene(true);
        // Four squares away, so the same checker colour; the camera looks from the shadow side.
        let far = shadow + Vector3::new(-2.0, 0.0, 0.0);
        let cam = Camera::following(shadow, 5.0, 225.0, 35.0, 160, 120);
        let image = render(&scene, &cam);
        let pixel_at = |image: &Image, p: Point3<f32>| {
            let (x, y) = cam.project(p).expect("point in front of the camera");
            image
                .pixel(x as u32, y as u32)
                .expect("point inside the image")
        };
        let under = pixel_at(&image, shadow);
        let away = pixel_at(&image, far);
        assert!(
            under[2].abs_diff(under[0]) < 20,
            "{under:?} shows the sphere, not the ground"
        );
        assert!(
            luminance(under) < 0.75 * luminance(away),
            "{under:?} vs {away:?}"
        );
        let (bare, _) = shadow_scene(false);
        let unshadowed = pixel_at(&render(&bare, &cam), shadow);
        assert!(luminance(under) < 0.75 * luminance(unshadowed));
    }

    /// A few dozen shapes scattered around the origin, from a fixed pseudo-random sequence.
    fn cluttered_scene() -> Scene {
        let mut state = 12345u32;
        let mut next = move || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let mut items = Vec::new();
        for i in 0..30 {
            let c = Point3::new(next() * 4.0, next() * 4.0, 0.3 + next() * 0.5);
            let shape = match i % 3 {
                0 => Shape::Sphere {
                    center: c,
                    radius: 0.2,
                },
                1 => Shape::Capsule {
                    a: c,
                    b: c + Vector3::new(next(), next(), next()),
                    radius: 0.1,
                },
                _ => Shape::Cuboid {
                    pose: Isometry3::new(c.coords, Vector3::new(next(), next(), next())),
                    half_extents: Vector3::new(0.2, 0.1, 0.15),
                },
            };
            items.push(Item {
                shape,
                color: [200, 100, 50],
            });
        }
        Scene {
            items,
            ground: Some(0.0),
        }
    }

    #[test]
    fn screen_bounds_contain_every_hit() {
        let scene = cluttered_scene();
        let cam = Camera::following(Point3::new(0.0, 0.0, 0.3), 2.5, 40.0, 30.0, 80, 60);
        let tracer = Tracer::new(&scene, &cam);
        let mut hits = 0;
        for y in 0..60 {
            for x in 0..80 {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let ray = cam.ray(px, py).expect("ray");
                for item in &tracer.items {
                    if item.shape.intersect(&ray).is_some() {
                        hits += 1;
                        let s = item.screen;
                        assert!(px >= s[0] && px <= s[2] && py >= s[1] && py <= s[3]);
                    }
                }
            }
        }
        assert!(hits > 100, "scene too sparse to test culling ({hits} hits)");
    }

    #[test]
    fn shadow_grid_finds_every_blocker() {
        let scene = cluttered_scene();
        let cam = Camera::following(Point3::origin(), 3.0, 0.0, 30.0, 8, 8);
        let tracer = Tracer::new(&scene, &cam);
        let mut blocked = 0;
        for i in 0..100 {
            for j in 0..100 {
                let p = Point3::new(i as f32 * 0.06 - 3.0, j as f32 * 0.06 - 3.0, 0.0);
                let r = Ray::new(p, tracer.sun).expect("sun ray");
                let truth = tracer
                    .items
                    .iter()
                    .any(|it| it.may_hit(&r, f32::INFINITY) && it.shape.intersect(&r).is_some());
                let listed = tracer.shadows.candidates(p);
                if truth {
                    blocked += 1;
                    let found = listed
                        .iter()
                        .any(|&k| tracer.items[k].shape.intersect(&r).is_some());
                    assert!(found, "blocker at {p:?} missing from its grid cell");
                }
            }
        }
        assert!(
            blocked > 300,
            "too few shadowed points ({blocked}) to test the grid"
        );
    }

    #[test]
    fn checker_alternates_and_blurs_to_grey_far_away() {
        let down = Vector3::new(0.0, 0.0, -1.0);
        assert!(checker(0.25, 0.25, down, 1e-4) < 1e-3);
        assert!(checker(0.75, 0.25, down, 1e-4) > 0.999);
        assert!(checker(0.75, 0.75, down, 1e-4) < 1e-3);
        assert!(checker(-0.25, 0.25, down, 1e-4) > 0.999);
        assert!((checker(0.3, 0.1, down, 20.0) - 0.5).abs() < 0.05);
    }

    #[test]
    fn overlay_text_draws_the_glyph_bitmap() {
        let mut image = Image::new(20, 12);
        let plain = TextStyle {
            scale: 1,
            color: [255, 255, 255],
            shadow: None,
        };
        // '1' is columns 00 42 7F 40 00: column 2 is a full bar.
        assert_eq!(overlay_text(&mut image, 1, 1, "1", &plain), 5);
        for y in 1..8 {
            assert_eq!(image.pixel(3, y), Some([255; 3]), "row {y}");
        }
        assert_eq!(image.pixel(1, 1), Some([0; 3]));
        assert_eq!(image.pixel(3, 8), Some([0; 3]));
        assert_eq!(
            overlay_text(&mut Image::new(4, 4), 0, 0, "11\n1", &plain),
            11
        );
        let big = TextStyle { scale: 2, ..plain };
        assert_eq!(overlay_text(&mut Image::new(4, 4), -3, -3, "1", &big), 10);
    }

    #[test]
    fn overlay_text_shadow_and_unknown_characters() {
        let mut shaded = Image::new(12, 12);
        shaded.rgb.fill(100);
        overlay_text(&mut shaded, 0, 0, "1", &TextStyle::default());
        // The bar of '1' at x = 2 stays white and casts its black shadow one pixel right.
        assert_eq!(shaded.pixel(2, 3), Some([255; 3]));
        assert_eq!(shaded.pixel(3, 3), Some([0; 3]));
        assert_eq!(shaded.pixel(3, 9), Some([100; 3]));
        let (mut a, mut b) = (Image::new(12, 10), Image::new(12, 10));
        overlay_text(&mut a, 0, 0, "é", &TextStyle::default());
        overlay_text(&mut b, 0, 0, "?", &TextStyle::default());
        assert_eq!(a, b);
    }

    #[test]
    fn palette_keeps_a_few_colours_exact() {
        let mut image = Image::new(10, 10);
        let colors = [[200, 30, 30], [20, 180, 40], [90, 90, 240]];
        for (i, p) in image.rgb.chunks_exact_mut(3).enumerate() {
            p.copy_from_slice(&colors[i % 3]);
        }
        let mut palette = Palette::fit(&image);
        assert_eq!(palette.colors.len(), 3 + CUBE_LEVELS.pow(3));
        for c in colors {
            let index = palette.index_of(c);
            assert_ne!(index, TRANSPARENT);
            assert_eq!(palette.colors[usize::from(index)], c);
        }
    }

    /// Decodes a GIF into the images a viewer would show, applying transparency and offsets.
    fn decode_gif(bytes: &[u8]) -> (u16, u16, Vec<Image>, Vec<u16>) {
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(bytes).expect("valid GIF header");
        let (w, h) = (decoder.width(), decoder.height());
        let mut canvas = Image::new(w.into(), h.into());
        let (mut shown, mut delays) = (Vec::new(), Vec::new());
        while let Some(frame) = decoder.read_next_frame().expect("valid GIF frame") {
            let fw = usize::from(frame.width);
            for (i, p) in frame.buffer.chunks_exact(4).enumerate() {
                if p[3] != 0 {
                    let x = u32::from(frame.left) + (i % fw) as u32;
                    let y = u32::from(frame.top) + (i / fw) as u32;
                    canvas.set_pixel(x, y, [p[0], p[1], p[2]]);
                }
            }
            shown.push(canvas.clone());
            delays.push(frame.delay);
        }
        (w, h, shown, delays)
    }

    #[test]
    fn gif_round_trip_keeps_frames_size_and_colours() {
        let (w, h) = (48, 36);
        let frames: Vec<Image> = [0.0, 0.3, 0.6, 0.6, 0.9]
            .iter()
            .map(|&x| {
                let mut scene = cluttered_scene();
                scene.items.truncate(6);
                scene.items.push(Item {
                    shape: sphere([x, 0.0, 0.5], 0.3),
                    color: [230, 200, 30],
                });
                let cam = Camera::following(Point3::new(0.0, 0.0, 0.4), 3.0, 250.0, 25.0, w, h);
                render(&scene, &cam)
            })
            .collect();
        let path = temp_path("round-trip.gif");
        let mut writer = GifWriter::create(&path, w, h, 25.0).expect("create GIF");
        for f in &frames {
            writer.push(f).expect("push frame");
        }
        assert_eq!(writer.frame_count(), 5);
        writer.finish().expect("finish GIF");
        let bytes = std::fs::read(&path).expect("read GIF back");
        // Best effort: a leftover file in the temp dir is harmless.
        let _ = std::fs::remove_file(&path);

        let (dw, dh, shown, delays) = decode_gif(&bytes);
        assert_eq!((u32::from(dw), u32::from(dh)), (w, h));
        assert_eq!(shown.len(), frames.len());
        assert_eq!(delays, vec![4; 5]);
        for (k, (original, decoded)) in frames.iter().zip(&shown).enumerate() {
            let diffs: Vec<u32> = original
                .rgb
                .iter()
                .zip(&decoded.rgb)
                .map(|(a, b)| u32::from(a.abs_diff(*b)))
                .collect();
            let mean = diffs.iter().sum::<u32>() as f32 / diffs.len() as f32;
            let worst = diffs.iter().copied().max().unwrap_or(0);
            assert!(
                mean < 4.0 && worst < 64,
                "frame {k}: mean error {mean}, worst {worst}"
            );
        }
    }

    #[test]
    fn gif_delays_keep_the_frame_rate_on_average() {
        let writer = GifWriter::new(Vec::new(), 4, 4, 30.0).expect("valid parameters");
        let delays: Vec<u16> = (0..30).map(|k| writer.delay_of(k)).collect();
        assert!(delays.iter().all(|&d| d == 3 || d == 4));
        assert_eq!(delays.iter().map(|&d| u32::from(d)).sum::<u32>(), 100);
    }

    #[test]
    fn gif_writer_rejects_bad_input() {
        assert!(matches!(
            GifWriter::new(Vec::new(), 8, 8, 0.0),
            Err(RenderError::InvalidFps(_))
        ));
        assert!(matches!(
            GifWriter::new(Vec::new(), 8, 8, f32::NAN),
            Err(RenderError::InvalidFps(_))
        ));
        for (w, h) in [(0, 8), (8, 0), (70_000, 8)] {
            assert!(matches!(
                GifWriter::new(Vec::new(), w, h, 25.0),
                Err(RenderError::InvalidSize { .. })
            ));
        }
        let missing_dir = temp_path("no-such-dir").join("out.gif");
        assert!(matches!(
            GifWriter::create(&missing_dir, 8, 8, 25.0),
            Err(RenderError::Create { .. })
        ));
        assert!(matches!(
            GifWriter::new(Vec::new(), 8, 8, 25.0).map(GifWriter::finish),
            Ok(Err(RenderError::NoFrames))
        ));
        let mut writer = GifWriter::new(Vec::new(), 8, 8, 25.0).expect("valid parameters");
        assert!(matches!(
            writer.push(&Image::new(8, 9)),
            Err(RenderError::FrameMismatch { .. })
        ));
        let mut short = Image::new(8, 8);
        short.rgb.pop();
        assert!(matches!(
            writer.push(&short),
            Err(RenderError::FrameMismatch { .. })
        ));
        writer.push(&Image::new(8, 8)).expect("a well-formed frame");
        let bytes = writer.finish().expect("finish");
        assert_eq!(decode_gif(&bytes).2.len(), 1);
    }
}

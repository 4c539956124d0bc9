//! One time step, from the sun and the rotation to the irradiance on every surface: the
//! scene (`scene.rs`), its view factors (`sweep.rs`, plus reciprocity and the far
//! ground's limits), the sources, and the reflections.

use super::model::{PvArray, Reflections, Side};
use super::scene::{GeometryError, StepScene, Surface, SurfaceKind};
use super::sky::{perez_poa_diffuse, split_diffuse, sun_in_section};
use super::sweep::{Found, Sweep, SweepStats};
use crate::geometry::DVec2;

/// The weather and the rotation of one time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInput {
    /// Solar zenith angle, degrees (below 90: the sun is up).
    pub zenith: f64,
    /// Solar azimuth, degrees clockwise from north.
    pub azimuth: f64,
    /// Direct normal irradiance, W/m².
    pub dni: f64,
    /// Diffuse horizontal irradiance, W/m².
    pub dhi: f64,
    /// Extraterrestrial normal irradiance, W/m² (used by the Perez sky only).
    pub dni_extra: f64,
    /// Rotation of every row, rad (see [`PvArray::rotation_from_tilt`](super::PvArray::rotation_from_tilt)); `None`: the array's
    /// fixed tilt.
    pub rotation: Option<f64>,
    /// The ground's albedo at this step, replacing a uniform albedo.
    pub albedo: Option<f64>,
}

/// View factors of a step's surfaces, sparse: `F_ij` for receiver `i` (the fraction of
/// what leaves `i`'s face that reaches `j`'s face first, through semi-transparent
/// modules weighted by their transmittances), with what reaches the sky and what the
/// absorbing tubes take.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewFactors {
    start: Vec<u32>,
    cols: Vec<u32>,
    vals: Vec<f64>,
    /// View factor of each surface to the sky.
    pub sky: Vec<f64>,
    /// View factor of each surface to the torque tubes.
    pub tubes: Vec<f64>,
}

impl ViewFactors {
    /// The non-zero `(j, F_ij)` of surface `i`, by increasing `j`.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (a, b) = (self.start[i] as usize, self.start[i + 1] as usize);
        self.cols[a..b]
            .iter()
            .zip(&self.vals[a..b])
            .map(|(&j, &v)| (j as usize, v))
    }

    /// `F_ij`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (a, b) = (self.start[i] as usize, self.start[i + 1] as usize);
        match self.cols[a..b].binary_search(&(j as u32)) {
            Ok(k) => self.vals[a + k],
            Err(_) => 0.0,
        }
    }

    /// Number of surfaces.
    pub fn len(&self) -> usize {
        self.sky.len()
    }

    /// No surfaces.
    pub fn is_empty(&self) -> bool {
        self.sky.is_empty()
    }
}

/// The irradiance on one surface, W/m², and where it comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Irradiance {
    /// Everything that reaches the face.
    pub incident: f64,
    /// The beam.
    pub direct: f64,
    /// The circumsolar sky (Perez).
    pub circumsolar: f64,
    /// The horizon band (Perez).
    pub horizon: f64,
    /// The isotropic sky.
    pub isotropic: f64,
    /// Reflected by the ground.
    pub ground: f64,
    /// Reflected by the rows.
    pub rows: f64,
}

/// One solved time step: its surfaces, view factors and irradiance.
#[derive(Clone, Debug, PartialEq)]
pub struct StepSolution {
    /// The surfaces: rows' faces first (row by row, front then back), then the ground
    /// from `−x` to `+x`.
    pub surfaces: Vec<Surface>,
    /// Their view factors.
    pub view_factors: ViewFactors,
    /// Their irradiance.
    pub irradiance: Vec<Irradiance>,
    /// Each row's ends (at `−width/2` and `+width/2` along the rotated row).
    pub rows: Vec<[DVec2; 2]>,
    /// Each torque tube's corners.
    pub tubes: Vec<Vec<DVec2>>,
    /// The unit direction towards the sun in the cross-section, if it is up.
    pub sun: Option<DVec2>,
}

impl StepSolution {
    /// Length-weighted mean of `f` over the surfaces of a row's face (and one cell).
    pub fn face_mean(
        &self,
        row: usize,
        side: Side,
        cell: Option<u32>,
        f: impl Fn(&Irradiance) -> f64,
    ) -> f64 {
        let mut sum = 0.0;
        let mut len = 0.0;
        for (s, irr) in self.surfaces.iter().zip(&self.irradiance) {
            if let SurfaceKind::Row {
                row: r,
                side: sd,
                cell: c,
            } = s.kind
            {
                if r as usize == row && sd == side && cell.is_none_or(|x| x == c) {
                    sum += s.length * f(irr);
                    len += s.length;
                }
            }
        }
        sum / len
    }

    /// The energy balance of the reflections on a finite scene, W per metre of row:
    /// `(into the scene, absorbed by the surfaces, sent to the sky or the tubes)`.
    /// Light that crosses a semi-transparent module is counted where it arrives, so this
    /// closes only for opaque modules.
    pub fn energy(&self) -> (f64, f64, f64) {
        let mut input = 0.0;
        let mut absorbed = 0.0;
        let mut escaped = 0.0;
        for (i, (s, h)) in self.surfaces.iter().zip(&self.irradiance).enumerate() {
            let external = h.direct + h.circumsolar + h.horizon + h.isotropic;
            input += s.length * external;
            absorbed += s.length * (1.0 - s.reflectance) * h.incident;
            escaped += s.length
                * s.reflectance
                * h.incident
                * (self.view_factors.sky[i] + self.view_factors.tubes[i]);
        }
        (input, absorbed, escaped)
    }
}

/// One thread's working memory for steps.
#[derive(Default)]
pub(crate) struct Worker {
    pub scene: StepScene,
    sweep: Sweep,
    found: Found,
    triplets: Vec<(u32, u32, f64)>,
    pub vf: ViewFactors,
    pub irr: Vec<Irradiance>,
    external: Vec<f64>,
    h: Vec<f64>,
    pub sun: Option<DVec2>,
}

impl Worker {
    pub fn stats(&self) -> SweepStats {
        self.sweep.stats
    }

    /// Solve one step; the results stay in `self`.
    pub fn solve(&mut self, array: &PvArray, input: &StepInput) -> Result<(), GeometryError> {
        let phi = input
            .rotation
            .or_else(|| array.fixed_rotation())
            .unwrap_or(0.0);
        let rotation = vec![phi; array.rows.len()];
        let s2 = sun_in_section(input.zenith, input.azimuth, array.axis_azimuth);
        let up = input.zenith < 90.0 && s2.length() > 0.0;
        self.sun = up.then(|| s2 / s2.length());
        self.scene = StepScene::build(array, &rotation, self.sun, input.albedo)?;
        self.view_factors();
        self.sources(array, input, s2, &rotation);
        self.reflect(array);
        Ok(())
    }

    /// A copy of the results, for a caller that keeps the step.
    pub fn solution(&self) -> StepSolution {
        StepSolution {
            surfaces: self.scene.surfaces.clone(),
            view_factors: self.vf.clone(),
            irradiance: self.irr.clone(),
            rows: self.scene.rows.clone(),
            tubes: self.scene.tubes.clone(),
            sun: self.sun,
        }
    }

    fn view_factors(&mut self) {
        let sc = &self.scene;
        let n = sc.surfaces.len();
        self.found.reset(n);
        for c in &sc.carriers {
            self.sweep
                .run(&sc.points, &sc.pieces, c, n, &mut self.found);
        }
        let len = |i: u32| sc.surfaces[i as usize].length;
        let is_ground = |i: u32| i as usize >= sc.first_ground;
        self.triplets.clear();
        for &(from, to, m) in &self.found.pairs {
            self.triplets.push((from, to, m / (2.0 * len(from))));
            if !sc.ground_swept && is_ground(to) && !sc.surfaces[to as usize].infinite {
                self.triplets.push((to, from, m / (2.0 * len(to))));
            }
        }
        if let Some((l, r)) = sc.far {
            let (sl, sr) = (&sc.surfaces[l as usize], &sc.surfaces[r as usize]);
            // From far along one half-line the other one subtends the angle between the
            // way back and the other's direction.
            let f = |own: &Surface, other: &Surface| {
                if other.b.dot(own.normal) > 0.0 {
                    0.5 * (1.0 + other.b.dot(own.b))
                } else {
                    0.0
                }
            };
            let (flr, frl) = (f(sl, sr), f(sr, sl));
            if flr > 0.0 {
                self.triplets.push((l, r, flr));
            }
            if frl > 0.0 {
                self.triplets.push((r, l, frl));
            }
        }
        self.triplets
            .sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
        let vf = &mut self.vf;
        vf.start.clear();
        vf.cols.clear();
        vf.vals.clear();
        vf.start.push(0);
        let mut t = 0;
        for i in 0..n as u32 {
            while t < self.triplets.len() && self.triplets[t].0 == i {
                let (_, j, v) = self.triplets[t];
                if vf.cols.len() > vf.start[i as usize] as usize && *vf.cols.last().unwrap() == j {
                    *vf.vals.last_mut().unwrap() += v;
                } else {
                    vf.cols.push(j);
                    vf.vals.push(v);
                }
                t += 1;
            }
            vf.start.push(vf.cols.len() as u32);
        }
        vf.sky.clear();
        vf.tubes.clear();
        for i in 0..n {
            let s = &sc.surfaces[i];
            let swept = !is_ground(i as u32) || (sc.ground_swept && !s.infinite);
            if swept {
                vf.sky.push(self.found.sky[i] / (2.0 * s.length));
                vf.tubes.push(self.found.black[i] / (2.0 * s.length));
            } else {
                let (a, b) = (vf.start[i] as usize, vf.start[i + 1] as usize);
                let seen: f64 = vf.vals[a..b].iter().sum();
                vf.sky.push(1.0 - seen);
                vf.tubes.push(0.0);
            }
        }
    }

    /// The light from the sun and the sky on each surface, before any reflection.
    fn sources(&mut self, array: &PvArray, input: &StepInput, s2: DVec2, rotation: &[f64]) {
        let sc = &self.scene;
        let up = self.sun.is_some();
        let dni = if up { input.dni } else { 0.0 };
        let dhi = input.dhi;
        let z = input.zenith;
        let cos_z = z.to_radians().cos();
        let (diffuse, perez) = split_diffuse(&array.sky, z, input.dni, dhi, input.dni_extra);
        // pvfactors drops the diffuse parts on a plane whose Perez diffuse is 0.
        let plane_ok = |tilt: f64, cos_aoi: f64| {
            perez.is_none() || perez_poa_diffuse(&diffuse, dhi, tilt, cos_aoi, z) > 0.0
        };
        let front_of = |k: usize| DVec2::new(-rotation[k].sin(), rotation[k].cos());
        let tilt_of = |k: usize| rotation[k].abs().to_degrees();
        let sky_ok = plane_ok(tilt_of(0), s2.dot(front_of(0)));
        let iso = if sky_ok { diffuse.isotropic } else { 0.0 };
        let ground_circ_ok = {
            let c = s2.dot(front_of(0));
            if c >= 0.0 {
                sky_ok
            } else {
                plane_ok(180.0 - tilt_of(0), -c)
            }
        };
        let b_front = cos_z.max(85f64.to_radians().cos());
        self.irr.clear();
        self.external.clear();
        for (i, s) in sc.surfaces.iter().enumerate() {
            let cos_aoi = s2.dot(s.normal);
            let direct = dni * cos_aoi.max(0.0) * s.beam;
            let (circ, horizon) = match (perez, s.kind) {
                (None, _) => (0.0, 0.0),
                (Some(_), SurfaceKind::Ground) => {
                    let c = if up && ground_circ_ok && cos_aoi > 0.0 {
                        diffuse.circumsolar * cos_aoi / cos_z * s.beam
                    } else {
                        0.0
                    };
                    (c, 0.0)
                }
                (Some((band, shade_front)), SurfaceKind::Row { row, side, .. }) => {
                    let k = row as usize;
                    let tilt = tilt_of(k);
                    let front_ok = plane_ok(tilt, s2.dot(front_of(k)));
                    let circ = match side {
                        Side::Front if up && front_ok => {
                            diffuse.circumsolar * cos_aoi.max(0.0) / b_front * s.beam
                        }
                        Side::Back if up && cos_aoi > 0.0 && plane_ok(180.0 - tilt, cos_aoi) => {
                            diffuse.circumsolar * cos_aoi / cos_z * s.beam
                        }
                        _ => 0.0,
                    };
                    let band_poa = if front_ok {
                        (diffuse.horizon * tilt.to_radians().sin()).abs()
                    } else {
                        0.0
                    };
                    let hidden = if side == Side::Back || shade_front {
                        sc.horizon_hidden(i, band)
                    } else {
                        0.0
                    };
                    (circ, band_poa * (1.0 - hidden))
                }
            };
            let isotropic = iso * self.vf.sky[i];
            self.irr.push(Irradiance {
                incident: 0.0,
                direct,
                circumsolar: circ,
                horizon,
                isotropic,
                ground: 0.0,
                rows: 0.0,
            });
            self.external.push(direct + circ + horizon + isotropic);
        }
    }

    /// The reflections: `H = E + F ρ H` (Gauss–Seidel until nothing changes), or one
    /// reflection from the ground.
    fn reflect(&mut self, array: &PvArray) {
        let sc = &self.scene;
        let n = sc.surfaces.len();
        let rho: Vec<f64> = sc.surfaces.iter().map(|s| s.reflectance).collect();
        self.h.clear();
        self.h.extend_from_slice(&self.external);
        let fg = sc.first_ground;
        match array.reflections {
            Reflections::Single => {
                for i in 0..fg {
                    let mut add = 0.0;
                    for (j, f) in self.vf.row(i) {
                        if j >= fg {
                            add += f * rho[j] * self.external[j];
                        }
                    }
                    self.h[i] += add;
                }
            }
            Reflections::Multi => {
                let scale = self.external.iter().fold(0.0f64, |m, &x| m.max(x.abs()));
                for _ in 0..500 {
                    let mut change = 0.0f64;
                    for i in 0..n {
                        let mut v = self.external[i];
                        for (j, f) in self.vf.row(i) {
                            v += f * rho[j] * self.h[j];
                        }
                        change = change.max((v - self.h[i]).abs());
                        self.h[i] = v;
                    }
                    if !(change > 1e-15 * scale) {
                        break;
                    }
                }
            }
        }
        for i in 0..n {
            let mut g = 0.0;
            let mut r = 0.0;
            for (j, f) in self.vf.row(i) {
                let b = f * rho[j] * self.h_of(j, array);
                if j >= fg {
                    g += b;
                } else {
                    r += b;
                }
            }
            let irr = &mut self.irr[i];
            irr.ground = g;
            irr.rows = r;
            irr.incident = self.h[i];
        }
    }

    /// The irradiance that `j` reflects from: its solved value, or under single bounce
    /// its external light (rows then reflect nothing).
    fn h_of(&self, j: usize, array: &PvArray) -> f64 {
        match array.reflections {
            Reflections::Multi => self.h[j],
            Reflections::Single => {
                if j >= self.scene.first_ground {
                    self.external[j]
                } else {
                    0.0
                }
            }
        }
    }
}

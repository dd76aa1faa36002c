//! The exact Monte Carlo of the canonical problems, the calibration's targets (module docs of [`super`]): a pencil
//! beam entering an index-matched half-space, or a sphere, at normal incidence.

use glam::DVec3;
use msnet_medium::fresnel::fresnel_reflectance;
use msnet_medium::{HenyeyGreenstein, stream_seed};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use super::*;
use crate::precompute::{BATCHES, CHUNK, MAX_SCATTERINGS, ROULETTE_THRESHOLD};

/// Exact analog Monte Carlo of a unit-power pencil beam entering the index-matched half-space `z > 0` at the origin
/// along `+z`: the power leaving through `z = 0` after exactly 1, 2 and ≥ 3 scatterings (module docs).
/// `kill_radius` in mfp: photons colliding farther than that from the entry point are dropped.
pub fn half_space_exitance(
    albedo: f64,
    g: f64,
    kill_radius: Option<f64>,
    photons: u64,
    seed: u64,
) -> Result<ExitanceEstimate, HalfSpaceError> {
    canonical_exitance(
        albedo,
        g,
        Canonical::HalfSpace { kill_radius },
        photons,
        seed,
    )
}

/// Exact analog Monte Carlo of a unit-power pencil beam entering an index-matched sphere of radius `radius` (mfp) at
/// its pole along the inward normal: the power leaving through the sphere after exactly 1, 2 and ≥ 3 scatterings
/// (the exit cosine is taken against the outward normal at the exit point). The same walk as
/// [`half_space_exitance`]; a photon that leaves the sphere is gone (the medium is convex), so no kill radius is
/// needed, even at α = 1.
pub fn sphere_exitance(
    albedo: f64,
    g: f64,
    radius: f64,
    photons: u64,
    seed: u64,
) -> Result<ExitanceEstimate, HalfSpaceError> {
    canonical_exitance(albedo, g, Canonical::Sphere { radius }, photons, seed)
}

/// The exact Monte Carlo of either canonical problem.
pub fn canonical_exitance(
    albedo: f64,
    g: f64,
    case: Canonical,
    photons: u64,
    seed: u64,
) -> Result<ExitanceEstimate, HalfSpaceError> {
    canonical_exitance_at(albedo, g, case, 1.0, photons, seed)
}

/// [`canonical_exitance`] for a beam entering at incidence cosine `incidence` ∈ (0, 1] to the inward normal, tilted
/// toward +x: direction (√(1 − μ²), 0, μ). The exit-position bins are about the entry pole and mean what their
/// name says only at normal incidence.
pub fn canonical_exitance_at(
    albedo: f64,
    g: f64,
    case: Canonical,
    incidence: f64,
    photons: u64,
    seed: u64,
) -> Result<ExitanceEstimate, HalfSpaceError> {
    exitance_with(albedo, g, (case, 1.0), incidence, photons, seed)
}

/// [`canonical_exitance`] behind a smooth dielectric boundary of index `ior` (inside over outside): a photon that
/// meets the boundary from inside is reflected back in with Fresnel's probability ([`fresnel_reflectance`], total
/// internal reflection included) and leaves otherwise; the beam's unit power is the power the boundary let in.
/// At `ior` = 1 this is [`canonical_exitance`], draw for draw.
pub fn canonical_exitance_through(
    albedo: f64,
    g: f64,
    case: Canonical,
    ior: f64,
    photons: u64,
    seed: u64,
) -> Result<ExitanceEstimate, HalfSpaceError> {
    if !(ior > 0.0 && ior.is_finite()) {
        return Err(HalfSpaceError::InvalidIor(ior));
    }
    exitance_with(albedo, g, (case, ior), 1.0, photons, seed)
}

fn exitance_with(
    albedo: f64,
    g: f64,
    (case, ior): (Canonical, f64),
    incidence: f64,
    photons: u64,
    seed: u64,
) -> Result<ExitanceEstimate, HalfSpaceError> {
    if !(incidence > 0.0 && incidence <= 1.0) {
        return Err(HalfSpaceError::InvalidIncidence(incidence));
    }
    let (kill_radius, sphere_radius) = match case {
        Canonical::HalfSpace { kill_radius } => (kill_radius, None),
        Canonical::Sphere { radius } => {
            if !(radius > 0.0 && radius.is_finite()) {
                return Err(HalfSpaceError::InvalidSphereRadius(radius));
            }
            (Some(2.0 * radius * (1.0 + 1e-9)), Some(radius))
        }
    };
    if !(0.0..=1.0).contains(&albedo) {
        return Err(HalfSpaceError::AlbedoOutOfRange(albedo));
    }
    let hg = HenyeyGreenstein::new(g).map_err(|_| HalfSpaceError::AsymmetryOutOfRange(g))?;
    let kill_radius_sq = match kill_radius {
        None => f64::INFINITY,
        Some(r) if r > 0.0 => r * r,
        Some(r) => return Err(HalfSpaceError::InvalidKillRadius(r)),
    };
    if albedo >= 1.0 && !kill_radius_sq.is_finite() {
        return Err(HalfSpaceError::NoAbsorption(albedo));
    }
    if photons < BATCHES as u64 {
        return Err(HalfSpaceError::TooFewPhotons);
    }
    let per_batch = photons.div_ceil(BATCHES as u64);
    let chunks_per_batch = per_batch.div_ceil(CHUNK as u64);
    let walker = HalfSpaceWalker {
        albedo,
        hg,
        kill_radius_sq,
        sphere_radius,
        ior,
        start: DVec3::new(
            (1.0 - incidence * incidence).max(0.0).sqrt(),
            0.0,
            incidence,
        ),
    };

    // Every chunk of every batch in parallel, each with its own stream keyed by (batch, chunk), collected in order.
    let tallies: Vec<ExitTally> = (0..BATCHES as u64 * chunks_per_batch)
        .into_par_iter()
        .map(|index| {
            let (batch, k) = (index / chunks_per_batch, index % chunks_per_batch);
            let start = k * CHUNK as u64;
            let end = (start + CHUNK as u64).min(per_batch);
            let mut rng = Pcg64Mcg::seed_from_u64(stream_seed(seed, HALF_SPACE_STREAM + batch, k));
            let mut tally = ExitTally::default();
            for _ in start..end {
                walker.walk(&mut rng, &mut tally);
            }
            tally
        })
        .collect();

    // Batch means, reduced in order.
    let mut batches = Vec::with_capacity(BATCHES);
    let mut total = ExitTally::default();
    for chunk in tallies.chunks(chunks_per_batch as usize) {
        let mut batch = ExitTally::default();
        for t in chunk {
            batch.add(t);
        }
        total.add(&batch);
        batches.push(batch.scaled(1.0 / per_batch as f64));
    }
    let estimate = |f: &dyn Fn(&ExitTally) -> f64| mean_and_stderr(batches.iter().map(f));
    let n = (per_batch * BATCHES as u64) as f64;
    Ok(ExitanceEstimate {
        order1: estimate(&|t| t.order[0]),
        order2: estimate(&|t| t.order[1]),
        order3_plus: estimate(&|t| t.order[2]),
        total: estimate(&|t| t.order.iter().sum()),
        absorbed: estimate(&|t| t.absorbed),
        dropped: estimate(&|t| t.dropped),
        balance: estimate(&|t| t.order.iter().sum::<f64>() + t.absorbed + t.dropped),
        order3_plus_by_cosine: total.by_cosine.map(|v| v / n),
        order3_plus_by_position: total.by_position.map(|v| v / n),
        order3_plus_by_position_stderr: std::array::from_fn(|i| {
            estimate(&|t| t.by_position[i]).stderr
        }),
        photons: per_batch * BATCHES as u64,
        scattering_events: total.events,
    })
}

struct HalfSpaceWalker {
    albedo: f64,
    hg: HenyeyGreenstein,
    kill_radius_sq: f64,
    /// `Some(R)`: the medium is the sphere of radius R centred at (0, 0, R), not the half-space z > 0.
    sphere_radius: Option<f64>,
    /// The beam's direction at the entry point (+z at normal incidence).
    start: DVec3,
    /// The boundary's index of refraction, inside over outside (1: index-matched, no reflection).
    ior: f64,
}

impl HalfSpaceWalker {
    /// Whether a photon meeting the boundary from inside at cos θ = `mu` to the outward normal is reflected
    /// back in (never at a matched boundary, and then no random number is drawn).
    fn reflects(&self, mu: f64, rng: &mut Pcg64Mcg) -> bool {
        self.ior != 1.0 && rng.random::<f64>() < fresnel_reflectance(mu, 1.0 / self.ior)
    }
}

impl HalfSpaceWalker {
    /// One photon from the origin along +z until it leaves the medium, is dropped, or roulette ends it.
    fn walk(&self, rng: &mut Pcg64Mcg, tally: &mut ExitTally) {
        let mut pos = DVec3::ZERO;
        let mut dir = self.start;
        let mut weight = 1.0_f64;
        let mut scatterings = 0u32;
        loop {
            // Sample the distance to the next collision (σt = 1); 1 − u ∈ (0, 1] keeps the log finite.
            let t = -(1.0 - rng.random::<f64>()).ln();
            // Leave through the surface: the flight crosses z = 0 (never for the unscattered photon, dir = +z);
            // or, for the sphere (convex), its end lies outside.
            match self.sphere_radius {
                None => {
                    if pos.z + dir.z * t < 0.0 {
                        if self.reflects(-dir.z, rng) {
                            // Mirrored at the boundary point; the free path starts afresh (memoryless).
                            pos += dir * (-pos.z / dir.z);
                            pos.z = 0.0;
                            dir.z = -dir.z;
                            continue;
                        }
                        tally.exit(scatterings, weight, -dir.z);
                        return;
                    }
                }
                Some(r) => {
                    let q = pos - DVec3::new(0.0, 0.0, r);
                    let end = q + dir * t;
                    if end.length_squared() > r * r {
                        // The exit point q + s dir, |q + s dir| = r: its outward normal gives the exit cosine.
                        let b = q.dot(dir);
                        let s = -b + (b * b - (q.length_squared() - r * r)).max(0.0).sqrt();
                        let exit = q + dir * s;
                        let mu = (exit.dot(dir) / r).clamp(0.0, 1.0);
                        if self.reflects(mu, rng) {
                            let n = exit / r;
                            // A hair inside, so that the next flight starts in the medium.
                            pos = DVec3::new(0.0, 0.0, r) + exit * (1.0 - 1e-12);
                            dir = (dir - n * (2.0 * dir.dot(n))).normalize();
                            continue;
                        }
                        tally.exit(scatterings, weight, mu);
                        if scatterings >= 3 {
                            tally.by_position[exit_position_bin(-exit.z / r)] += weight;
                        }
                        return;
                    }
                }
            }
            pos += dir * t;
            tally.events += 1;
            if pos.length_squared() > self.kill_radius_sq {
                tally.dropped += weight;
                return;
            }
            // Scatter: the photon survives with weight α, the rest is absorbed.
            scatterings += 1;
            tally.absorbed += weight * (1.0 - self.albedo);
            weight *= self.albedo;
            if weight <= 0.0 {
                return;
            }
            if scatterings >= MAX_SCATTERINGS {
                tally.dropped += weight;
                return;
            }
            if weight < ROULETTE_THRESHOLD {
                let survive = weight / ROULETTE_THRESHOLD;
                if rng.random::<f64>() >= survive {
                    return;
                }
                weight /= survive;
            }
            dir = self.hg.sample(dir, [rng.random(), rng.random()]).w_out;
        }
    }
}

/// Weights leaving per order (1, 2, ≥ 3), absorbed and dropped, per chunk or batch.
#[derive(Debug, Clone, Default)]
struct ExitTally {
    order: [f64; 3],
    by_cosine: [f64; EXIT_COSINE_BINS],
    by_position: [f64; EXIT_POSITION_BINS],
    absorbed: f64,
    dropped: f64,
    events: u64,
}

impl ExitTally {
    fn exit(&mut self, scatterings: u32, weight: f64, mu: f64) {
        match scatterings {
            0 => {}
            1 => self.order[0] += weight,
            2 => self.order[1] += weight,
            _ => {
                self.order[2] += weight;
                let bin = ((mu * EXIT_COSINE_BINS as f64) as usize).min(EXIT_COSINE_BINS - 1);
                self.by_cosine[bin] += weight;
            }
        }
    }

    fn add(&mut self, o: &ExitTally) {
        for (a, b) in self.order.iter_mut().zip(o.order) {
            *a += b;
        }
        for (a, b) in self.by_cosine.iter_mut().zip(o.by_cosine) {
            *a += b;
        }
        for (a, b) in self.by_position.iter_mut().zip(o.by_position) {
            *a += b;
        }
        self.absorbed += o.absorbed;
        self.dropped += o.dropped;
        self.events += o.events;
    }

    fn scaled(&self, s: f64) -> Self {
        Self {
            order: self.order.map(|v| v * s),
            by_cosine: self.by_cosine.map(|v| v * s),
            by_position: self.by_position.map(|v| v * s),
            absorbed: self.absorbed * s,
            dropped: self.dropped * s,
            events: self.events,
        }
    }
}

fn mean_and_stderr(values: impl Iterator<Item = f64>) -> Estimate {
    let v: Vec<f64> = values.collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    Estimate {
        mean,
        stderr: (var / n).sqrt(),
    }
}

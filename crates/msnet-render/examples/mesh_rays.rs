//! Closest hits of the mesh bench's rays, repeated, for instruction counts under callgrind (steadier than
//! seconds on a host whose speed drifts): 4 096 rays from a sphere of radius 3 toward random points inside radius
//! 1, on the torus fixture's 9 216 triangles (`torus`) or the unit sphere as 131 072 (`sphere`).
//!
//! ```text
//! cargo build --release -p msnet-render --example mesh_rays
//! valgrind --tool=callgrind target/release/examples/mesh_rays torus 5      # then callgrind_annotate --inclusive=yes
//! target/release/examples/mesh_rays torus 200                              # rays per second
//! ```

use glam::DVec3;
use msnet_artifacts::mesh::{tessellated_sphere, torus};
use msnet_render::mesh::{Facing, MeshShape};
use rand::{RngExt, SeedableRng};

fn main() {
    let mut args = std::env::args().skip(1);
    let (Some(which), Some(reps)) = (
        args.next(),
        args.next().and_then(|r| r.parse::<usize>().ok()),
    ) else {
        eprintln!("usage: mesh_rays torus|sphere REPETITIONS");
        std::process::exit(2);
    };
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    let rays: Vec<(DVec3, DVec3)> = (0..4096)
        .map(|_| {
            let o = 3.0 * msnet_medium::sample_uniform_sphere([rng.random(), rng.random()]);
            let target = msnet_medium::sample_uniform_sphere([rng.random(), rng.random()])
                * rng.random::<f64>().cbrt();
            (o, (target - o).normalize())
        })
        .collect();
    let mesh = match which.as_str() {
        "sphere" => tessellated_sphere([0.0; 3], 1.0, 7),
        _ => torus([0.0; 3], 1.0, 0.4, 96, 48),
    };
    let shape = MeshShape::new(&mesh);
    let start = std::time::Instant::now();
    let hits: usize = (0..reps).map(|_| closest_hits(&shape, &rays)).sum();
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "{which}: {hits} hits, {:.3} M rays/s",
        (reps * rays.len()) as f64 / seconds / 1e6
    );
}

/// The closest hits of `rays` (its own function, for callgrind's inclusive count).
#[inline(never)]
fn closest_hits(shape: &MeshShape, rays: &[(DVec3, DVec3)]) -> usize {
    rays.iter()
        .filter_map(|&(o, d)| shape.closest_hit(o, d, 0.0, f64::INFINITY, Facing::Any))
        .count()
}

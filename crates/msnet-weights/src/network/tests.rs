//! The kernels against the f64 network and against each other, and the input warps.

use super::*;

fn norm_with(warp: InputWarp) -> Normalization {
    Normalization {
        warp,
        input_min: [0.0, -60.0, 0.0, 0.0],
        input_max: [60.0, 60.0, std::f32::consts::PI, std::f32::consts::PI],
        output_shift: -6.0,
        output_scale: 3.5,
    }
}

/// The network in f64 with exact tanh and exp (the trainer's arithmetic) on the f32 parameters.
fn reference(net: &ChannelNet, x: [f32; INPUTS]) -> f64 {
    let p: Vec<f64> = net.params.iter().map(|&v| v as f64).collect();
    let l = layers(net.arch, &p);
    let n = net.norm.inputs_f64(x.map(f64::from));
    let h1: Vec<f64> = (0..net.arch.hidden1)
        .map(|j| {
            (l.b1[j]
                + (0..INPUTS)
                    .map(|i| l.w1[j * INPUTS + i] * n[i])
                    .sum::<f64>())
            .tanh()
        })
        .collect();
    let mut y = l.b3;
    for k in 0..net.arch.hidden2 {
        let a = l.b2[k]
            + (0..net.arch.hidden1)
                .map(|j| l.w2[k * net.arch.hidden1 + j] * h1[j])
                .sum::<f64>();
        y += l.w3[k] * a.tanh();
    }
    (net.norm.output_shift as f64 + net.norm.output_scale as f64 * y).exp()
}

fn queries(n: usize) -> [Vec<f32>; INPUTS] {
    let mut state = 7_u32;
    let mut next = move || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / (1u32 << 24) as f32
    };
    std::array::from_fn(|i| {
        (0..n)
            .map(|_| match i {
                0 => 60.0 * next(),
                1 => 120.0 * next() - 60.0,
                _ => std::f32::consts::PI * next(),
            })
            .collect()
    })
}

/// Each warp maps the grid's ends to ±1 and the source to the middle of ρ's range, and the fourth root spreads
/// the first mean free path over more of the range than the square root (a 1000-mfp grid: 0.18 against 0.03).
#[test]
fn the_warps_map_the_grid_onto_the_input_range() {
    let wide = |warp| Normalization {
        input_min: [0.0, -1000.0, 0.0, 0.0],
        input_max: [1000.0, 1000.0, 3.0, 3.0],
        ..norm_with(warp)
    };
    for warp in [
        InputWarp::Linear,
        InputWarp::SignedSqrt,
        InputWarp::SignedFourthRoot,
    ] {
        let n = wide(warp);
        for i in 0..INPUTS {
            assert!((n.input_f64(i, n.input_min[i] as f64) + 1.0).abs() < 1e-12);
            assert!((n.input_f64(i, n.input_max[i] as f64) - 1.0).abs() < 1e-12);
        }
        assert!(n.input_f64(1, 0.0).abs() < 1e-12, "{warp:?}");
    }
    let first_mfp = |warp| (wide(warp).input_f64(0, 1.0) + 1.0) / 2.0;
    assert!((first_mfp(InputWarp::SignedSqrt) - 1e-3_f64.sqrt()).abs() < 1e-12);
    assert!((first_mfp(InputWarp::SignedFourthRoot) - 1e-3_f64.powf(0.25)).abs() < 1e-12);
    assert_eq!(
        InputWarp::from_code(InputWarp::SignedFourthRoot.code()),
        Some(InputWarp::SignedFourthRoot)
    );
    assert_eq!(
        InputWarp::from_code(InputWarp::Polar.code()),
        Some(InputWarp::Polar)
    );
    assert_eq!(InputWarp::from_code(4), None);
}

/// The polar map: the source to (−1, 0), the grid's farthest corner to +1 with its half-angle term (α = 45°), the
/// beam's axis ahead of and behind the source to −1 and +1, a point beside the source to 2 sin 45° − 1, the first
/// mean free path to (1/extent)^¼ of r's range; θ and φ as with the other warps. The kernels take the same map (J
/// at the source is finite).
#[test]
fn the_polar_warp_maps_distance_and_cosine() {
    let n = Normalization {
        input_min: [0.0, -1000.0, 0.0, 0.0],
        input_max: [1000.0, 1000.0, 3.0, 3.0],
        ..norm_with(InputWarp::Polar)
    };
    let close = |a: [f64; INPUTS], b: [f64; INPUTS]| {
        assert!(
            a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12),
            "{a:?} vs {b:?}"
        );
    };
    close(n.inputs_f64([0.0, 0.0, 0.0, 3.0]), [-1.0, 0.0, -1.0, 1.0]);
    let half_angle = |alpha: f64| 2.0 * (alpha / 2.0).sin() - 1.0;
    let corner = n.inputs_f64([1000.0, 1000.0, 1.5, 1.5]);
    close(
        corner,
        [1.0, half_angle(std::f64::consts::FRAC_PI_4), 0.0, 0.0],
    );
    let behind = n.inputs_f64([0.0, -500.0, 1.5, 1.5]);
    close(
        behind,
        [2.0 * (0.5 / 2_f64.sqrt()).powf(0.25) - 1.0, 1.0, 0.0, 0.0],
    );
    assert_eq!(n.inputs_f64([0.0, 500.0, 1.5, 1.5])[1], -1.0);
    let beside = n.inputs_f64([500.0, 0.0, 1.5, 1.5])[1];
    assert!((beside - half_angle(std::f64::consts::FRAC_PI_2)).abs() < 1e-12);
    let first_mfp = (n.inputs_f64([0.0, 1.0, 0.0, 0.0])[0] + 1.0) / 2.0;
    assert!((first_mfp - (1.0 / (1000.0 * 2_f64.sqrt())).powf(0.25)).abs() < 1e-12);
    let net = ChannelNet::pseudo_random(PAPER_ARCHITECTURE, n, 0.5, 9);
    assert!(net.eval([0.0, 0.0, 1.0, 1.0]).is_finite());
    // Next to the beam's axis ahead of the source 1 − z/r cancels in f32 unless written as ρ² / (r (r + z)): the
    // kernels agree with the f64 map there (the half-angle term's slope is largest there, 1 / r per unit of ρ).
    let net = ChannelNet::pseudo_random(PAPER_ARCHITECTURE, n, 1.5, 10);
    for (rho, z) in [
        (1e-3, 10.0),
        (2e-2, 300.0),
        (1e-5, 0.5),
        (0.3, 900.0),
        (0.0, 7.0),
        (0.0, -7.0),
    ] {
        let x = [rho, z, 1.0, 1.0];
        let exact = reference(&net, x);
        for (name, kernel) in kernels() {
            let mut j = [0.0_f32];
            kernel(&net, x.each_ref().map(std::slice::from_ref), &mut j);
            assert!(
                (j[0] as f64 / exact - 1.0).abs() < 2e-5,
                "{name} at ({rho}, {z}): {} vs {exact}",
                j[0]
            );
        }
    }
}

/// A kernel evaluating J for a batch.
type Kernel = fn(&ChannelNet, [&[f32]; INPUTS], &mut [f32]);

/// Every kernel this CPU can run, by name.
fn kernels() -> Vec<(&'static str, Kernel)> {
    let mut k: Vec<(&'static str, Kernel)> =
        vec![("portable", |n, x, o| n.batch::<Lanes, true>(x, o))];
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: checked just above.
            k.push(("avx2+fma", |n, x, o| unsafe {
                n.batch_avx2_fma::<true>(x, o)
            }));
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: checked just above.
            k.push(("avx512f", |n, x, o| unsafe { n.batch_avx512::<true>(x, o) }));
        }
    }
    k
}

/// The f32 kernels against the f64 network with exact tanh and exp, for weights of a trained network's size
/// (±0.5) and larger (±1.5, pre-activations well into saturation), a width other than the paper's, and each
/// input warp.
#[test]
fn every_kernel_matches_the_f64_network() {
    let x = queries(1003);
    for (arch, amplitude, seed, warp) in [
        (PAPER_ARCHITECTURE, 0.5, 1, InputWarp::SignedSqrt),
        (PAPER_ARCHITECTURE, 1.5, 2, InputWarp::SignedSqrt),
        (
            Architecture {
                hidden1: 13,
                hidden2: 7,
            },
            1.0,
            3,
            InputWarp::SignedSqrt,
        ),
        (PAPER_ARCHITECTURE, 0.5, 4, InputWarp::SignedFourthRoot),
        (PAPER_ARCHITECTURE, 1.5, 5, InputWarp::Linear),
        (PAPER_ARCHITECTURE, 0.5, 6, InputWarp::Polar),
        (PAPER_ARCHITECTURE, 1.5, 7, InputWarp::Polar),
    ] {
        let net = ChannelNet::pseudo_random(arch, norm_with(warp), amplitude, seed);
        let exact: Vec<f64> = (0..x[0].len())
            .map(|q| reference(&net, std::array::from_fn(|i| x[i][q])))
            .collect();
        for (name, kernel) in kernels() {
            let mut out = vec![0.0_f32; x[0].len()];
            kernel(&net, [&x[0], &x[1], &x[2], &x[3]], &mut out);
            let worst = out
                .iter()
                .zip(&exact)
                .map(|(&j, &e)| (j as f64 / e - 1.0).abs())
                .fold(0.0, f64::max);
            println!("{name}, {arch:?}, ±{amplitude}, {warp:?}: max rel. error of J {worst:.2e}");
            // f32 arithmetic on ~500 terms and ln J spread ×3.5: a few 1e-6.
            assert!(worst < 2e-5, "{name} {arch:?} {warp:?}: {worst:e}");
        }
    }
}

/// The fused kernels (AVX2 and AVX-512) give the same bits, and every kernel's result for a query does not
/// depend on the batch it is in (group position, padding of the last group), with either kind of input map.
#[test]
fn kernels_agree_across_widths_and_batch_positions() {
    let x = queries(45);
    for warp in [InputWarp::SignedSqrt, InputWarp::Polar] {
        kernels_agree_for(
            &x,
            &ChannelNet::pseudo_random(PAPER_ARCHITECTURE, norm_with(warp), 0.7, 5),
        );
    }
}

fn kernels_agree_for(x: &[Vec<f32>; INPUTS], net: &ChannelNet) {
    let mut fused: Option<Vec<u32>> = None;
    for (name, kernel) in kernels() {
        let mut all = vec![0.0_f32; 45];
        kernel(net, [&x[0], &x[1], &x[2], &x[3]], &mut all);
        for q in [0, 7, 8, 9, 17, 44] {
            let mut one = [0.0_f32];
            let single: [&[f32]; INPUTS] = std::array::from_fn(|i| &x[i][q..q + 1]);
            kernel(net, single, &mut one);
            assert_eq!(one[0].to_bits(), all[q].to_bits(), "{name}: query {q}");
        }
        if name != "portable" {
            let bits: Vec<u32> = all.iter().map(|v| v.to_bits()).collect();
            match &fused {
                None => fused = Some(bits),
                Some(f) => assert_eq!(f, &bits, "{name} differs from the other fused kernel"),
            }
        }
    }
}

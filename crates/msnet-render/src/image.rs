//! Image output (linear float32 OpenEXR, sRGB PNG preview) and the error metric of DESIGN.md §7.

use std::path::Path;

use msnet_artifacts::ArtifactError;

/// Write a linear RGB image (interleaved, top-left first) as float32 EXR, atomically, byte for byte the same for
/// the same pixels: RLE-compressed 64 × 64 tiles written in increasing order by one thread (the crate's default
/// writes chunks in whatever order its threads finish them, so equal images gave different files).
pub fn write_exr(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[f64],
) -> Result<(), ArtifactError> {
    msnet_artifacts::write_atomic(path, &encode_exr(path, width, height, rgb)?)
}

/// The bytes [`write_exr`] writes (`path` names the file in the error).
pub fn encode_exr(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[f64],
) -> Result<Vec<u8>, ArtifactError> {
    use exr::prelude::*;
    let channels = SpecificChannels::rgb(|Vec2(x, y)| {
        let k = (y * width + x) * 3;
        (rgb[k] as f32, rgb[k + 1] as f32, rgb[k + 2] as f32)
    });
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_encoded_channels((width, height), encoding, channels)
        .write()
        .non_parallel()
        .to_buffered(&mut bytes)
        .map_err(|e| ArtifactError::invalid(path, format!("cannot write EXR: {e}")))?;
    Ok(bytes.into_inner())
}

/// Read a float EXR written by [`write_exr`] (or any RGB EXR) into interleaved RGB. The header is checked
/// before any pixel is read (see [`check_exr_header`]); every value must be finite.
pub fn read_exr(path: &Path) -> Result<(usize, usize, Vec<f64>), ArtifactError> {
    read_exr_checked(path, None)
}

/// [`read_exr`] of an image that must be `width` × `height` (a reference or comparison for a render of that
/// size): a header of another size is refused before its pixels are allocated.
pub fn read_exr_sized(path: &Path, width: usize, height: usize) -> Result<Vec<f64>, ArtifactError> {
    read_exr_checked(path, Some((width, height))).map(|(_, _, data)| data)
}

/// Bytes per pixel of a read: the interleaved f64 RGB and the decoder's f32 RGBA block buffers.
const EXR_READ_BYTES_PER_PIXEL: f64 = 40.0;

/// Check an EXR's header against the file and the machine before reading pixels: the declared size against
/// `expected`, the memory its pixels need against [`msnet_artifacts::limits::memory_budget`], and the chunk
/// offset table (8 bytes per chunk, each chunk at least 8 more) — or, uncompressed, the whole pixel data —
/// against the file's length. Returns the declared (width, height).
pub fn check_exr_header(
    path: &Path,
    expected: Option<(usize, usize)>,
) -> Result<(usize, usize), ArtifactError> {
    let bad = |m: String| ArtifactError::invalid(path, m);
    let len = msnet_artifacts::file_len(path)?;
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| bad(format!("cannot read EXR header: {e}")))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| bad("EXR without a layer".into()))?;
    let (w, h) = (header.layer_size.width(), header.layer_size.height());
    if let Some((ew, eh)) = expected
        && (w, h) != (ew, eh)
    {
        return Err(bad(format!("{w}x{h}, the image is {ew}x{eh}")));
    }
    msnet_artifacts::limits::check_memory(
        &format!("an EXR of {w}x{h} pixels"),
        w as f64 * h as f64 * EXR_READ_BYTES_PER_PIXEL,
    )
    .map_err(|e| bad(e.to_string()))?;
    let chunks = header.chunk_count as f64;
    let least = if header.compression == exr::compression::Compression::Uncompressed {
        chunks * 16.0 + header.channels.bytes_per_pixel as f64 * w as f64 * h as f64
    } else {
        chunks * 16.0
    };
    if (len as f64) < least {
        return Err(bad(format!(
            "the header declares {w}x{h} pixels in {} chunks, which need at least {least} bytes; the file has {len}",
            header.chunk_count
        )));
    }
    Ok((w, h))
}

fn read_exr_checked(
    path: &Path,
    expected: Option<(usize, usize)>,
) -> Result<(usize, usize, Vec<f64>), ArtifactError> {
    use exr::prelude::*;
    check_exr_header(path, expected)?;
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| {
            (
                resolution.width(),
                resolution.height(),
                vec![0.0_f64; resolution.width() * resolution.height() * 3],
            )
        },
        |(w, _, data), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let k = (pos.y() * *w + pos.x()) * 3;
            data[k] = r as f64;
            data[k + 1] = g as f64;
            data[k + 2] = b as f64;
        },
    )
    .map_err(|e| ArtifactError::invalid(path, format!("cannot read EXR: {e}")))?;
    let (w, h, data) = image.layer_data.channel_data.pixels;
    if let Some(k) = data.iter().position(|v| !v.is_finite()) {
        return Err(ArtifactError::invalid(
            path,
            format!(
                "pixel ({}, {}) channel {} is {}: an image compared against must be finite",
                (k / 3) % w.max(1),
                (k / 3) / w.max(1),
                ["R", "G", "B"][k % 3],
                data[k]
            ),
        ));
    }
    Ok((w, h, data))
}

/// An sRGB 8-bit preview, exposure scaled so that the 99th percentile of luminance maps to 1.
pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[f64],
) -> Result<(), ArtifactError> {
    msnet_artifacts::write_atomic(path, &encode_png(path, width, height, rgb)?)
}

/// The bytes [`write_png`] writes (`path` names the file in the error).
pub fn encode_png(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[f64],
) -> Result<Vec<u8>, ArtifactError> {
    let mut lum: Vec<f64> = rgb
        .chunks(3)
        .map(|p| 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
        .filter(|v| v.is_finite())
        .collect();
    lum.sort_by(f64::total_cmp);
    let white = lum
        .get(lum.len() * 99 / 100)
        .copied()
        .unwrap_or(1.0)
        .max(1e-12);
    let encode = |v: f64| {
        let v = (v / white).clamp(0.0, 1.0);
        let s = if v <= 0.003_130_8 {
            12.92 * v
        } else {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    let bytes: Vec<u8> = rgb
        .iter()
        .map(|&v| encode(if v.is_finite() { v } else { 0.0 }))
        .collect();
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|e| ArtifactError::invalid(path, format!("cannot write PNG: {e}")))?;
        writer
            .write_image_data(&bytes)
            .map_err(|e| ArtifactError::invalid(path, format!("cannot write PNG: {e}")))?;
    }
    Ok(out)
}

/// Relative RMSE: √(mean over pixels and channels of (I − R)²) / mean(R); `None` where the reference has no
/// light (mean(R) ≤ 0: nothing to be relative to; it used to fall back to the absolute RMSE without saying so) or
/// the figure is not finite.
pub fn relative_rmse(image: &[f64], reference: &[f64]) -> Option<f64> {
    let n = reference.len() as f64;
    let mse = image
        .iter()
        .zip(reference)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / n;
    let mean = reference.iter().sum::<f64>() / n;
    Some(mse.sqrt() / mean).filter(|e| mean > 0.0 && e.is_finite())
}

/// The relative RMSE of `image` against the truth without the references' noise (DESIGN.md §7), from two
/// independent references of the same scene and frames: `½(E[(I − R₁)²] + E[(I − R₂)²]) − ½E[(R₁ − R₂)²]`
/// estimates `E[(I − T)²]` (each reference's noise adds its variance σ² to its own squared error, and
/// `E[(R₁ − R₂)²] = 2σ²`), over the references' mean. Sums in f64 over pixels and channels. `None` where the
/// references have no light or a figure is not finite.
pub fn noise_free_rmse(
    image: &[f64],
    reference: &[f64],
    reference2: &[f64],
) -> Option<msnet_artifacts::sidecar::NoiseFreeRecord> {
    let n = reference.len() as f64;
    let (mut to_both, mut between, mut sum) = (0.0, 0.0, 0.0);
    for ((i, a), b) in image.iter().zip(reference).zip(reference2) {
        to_both += 0.5 * ((i - a).powi(2) + (i - b).powi(2));
        between += (a - b).powi(2);
        sum += 0.5 * (a + b);
    }
    let mean = sum / n;
    let noise_variance = 0.5 * between / n;
    let error_variance = to_both / n - noise_variance;
    let record = msnet_artifacts::sidecar::NoiseFreeRecord {
        rel_rmse: error_variance.max(0.0).sqrt() / mean,
        reference_noise: noise_variance.sqrt() / mean,
        resolved: error_variance >= noise_variance,
    };
    (mean > 0.0 && record.rel_rmse.is_finite() && record.reference_noise.is_finite())
        .then_some(record)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_rmse_has_no_value_against_a_dark_reference() {
        assert_eq!(relative_rmse(&[2.0, 2.0], &[1.0, 1.0]), Some(1.0));
        assert_eq!(relative_rmse(&[1.0, 1.0], &[0.0, 0.0]), None);
        assert_eq!(relative_rmse(&[1.0, 1.0], &[-1.0, 0.5]), None);
    }

    /// References whose noises are orthogonal to each other and to the image's error, with equal energy (Walsh
    /// patterns over each group of four values, on which the error is constant): what independence gives in
    /// expectation holds here exactly, so the estimate is the error against the truth to rounding.
    #[test]
    fn noise_free_rmse_is_exact_for_orthogonal_reference_noise() {
        let n = 400;
        let truth: Vec<f64> = (0..n)
            .map(|k| 1.0 + (k as f64 * 0.37).sin().abs())
            .collect();
        let group = |k: usize| (k / 4) as f64;
        let image: Vec<f64> = (0..n)
            .map(|k| truth[k] + 0.03 * (group(k) * 0.7).sin())
            .collect();
        let amplitude = |k: usize| 0.3 * (1.0 + (group(k) * 1.3).cos().abs());
        let (w1, w2) = ([1.0, 1.0, -1.0, -1.0], [1.0, -1.0, 1.0, -1.0]);
        let r1: Vec<f64> = (0..n)
            .map(|k| truth[k] + amplitude(k) * w1[k % 4])
            .collect();
        let r2: Vec<f64> = (0..n)
            .map(|k| truth[k] + amplitude(k) * w2[k % 4])
            .collect();
        // The estimate's divisor is the references' mean, which here is the truth's only where w1 + w2 sums to
        // zero over a group: it does, so the mean is the truth's too.
        let exact = relative_rmse(&image, &truth).unwrap();
        let got = noise_free_rmse(&image, &r1, &r2).unwrap();
        assert!(
            (got.rel_rmse - exact).abs() < 1e-12,
            "{got:?} against {exact}"
        );
        let noise_rms = ((0..n).map(|k| amplitude(k).powi(2)).sum::<f64>() / n as f64).sqrt();
        let mean = truth.iter().sum::<f64>() / n as f64;
        assert!((got.reference_noise - noise_rms / mean).abs() < 1e-12);
        // The image's error (about 1.3 %) is far below the references' noise (about 28 %): not resolved, and
        // the raw error against one reference is mostly that noise.
        assert!(!got.resolved);
        assert!(relative_rmse(&image, &r1).unwrap() > 10.0 * exact);
    }

    /// Independent Gaussian references: the estimate agrees with the exact error within its standard error.
    #[test]
    fn noise_free_rmse_is_unbiased_for_independent_references() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let mut gaussian = move || {
            // Box–Muller.
            let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random::<f64>());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let n = 200_000;
        let (sigma, bias) = (0.3, 0.1);
        let image: Vec<f64> = (0..n)
            .map(|k| 1.0 + if k % 2 == 0 { bias } else { -bias })
            .collect();
        let mut noisy = || -> Vec<f64> { (0..n).map(|_| 1.0 + sigma * gaussian()).collect() };
        let (r1, r2) = (noisy(), noisy());
        let got = noise_free_rmse(&image, &r1, &r2).unwrap();
        // Per value the estimate is β² − βσ(z₁ + z₂) + σ²z₁z₂ (β = ±bias, z Gaussian): mean β², variance
        // 2σ²β² + σ⁴; the image's estimate is the mean of n of them. (Its divisor, the references' mean, is
        // 1 within σ/√n = 7e-4, well inside the tolerance.)
        let se = ((2.0 * sigma * sigma * bias * bias + sigma.powi(4)) / n as f64).sqrt();
        let estimate = got.rel_rmse.powi(2);
        assert!(
            (estimate - bias * bias).abs() < 4.0 * se + 2e-3 * bias * bias,
            "e² {estimate} against {} (4 SE = {})",
            bias * bias,
            4.0 * se
        );
        // ½(R₁ − R₂)² averages to σ² with a relative standard error √(2/n) = 0.32 %; its root half that.
        assert!((got.reference_noise - sigma).abs() < 4.0 * 0.0016 * sigma);
        assert!(
            !got.resolved,
            "a 10 % error under 30 % noise is not resolved"
        );
    }
}

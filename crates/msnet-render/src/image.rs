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
    msnet_artifacts::write_atomic(path, bytes.get_ref())
}

/// Read a float EXR written by [`write_exr`] (or any RGB EXR) into interleaved RGB.
pub fn read_exr(path: &Path) -> Result<(usize, usize, Vec<f64>), ArtifactError> {
    use exr::prelude::*;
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
    Ok((w, h, data))
}

/// An sRGB 8-bit preview, exposure scaled so that the 99th percentile of luminance maps to 1.
pub fn write_png(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[f64],
) -> Result<(), ArtifactError> {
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
    msnet_artifacts::write_atomic(path, &out)
}

/// Relative RMSE: √(mean over pixels and channels of (I − R)²) / mean(R).
pub fn relative_rmse(image: &[f64], reference: &[f64]) -> f64 {
    let n = reference.len() as f64;
    let mse = image
        .iter()
        .zip(reference)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / n;
    let mean = reference.iter().sum::<f64>() / n;
    if mean > 0.0 {
        mse.sqrt() / mean
    } else {
        mse.sqrt()
    }
}

//! `msnet-weights` reads, writes and evaluates the compact networks that replace the table: three networks
//! `4 → 20 → 20 → 1` (one per colour channel), 1623 float32 parameters, 6 636 bytes on disk.
//!
//! - [`format`]: the `.msnn` byte layout and its constants;
//! - [`network`]: one channel's network, its parameter order, batched evaluation (AVX-512 or AVX2 + FMA when the
//!   CPU has them, detected at run time; a single query is a batch of one);
//! - [`CompactModel`]: all three channels, encode/decode with every rejection a hostile or damaged file needs;
//! - [`decode_to_table`]: evaluate the networks at the cell centres of any grid, giving an `msnet_table::Table`.
//!
//! It knows nothing of training or rendering.
//!
//! ```
//! use msnet_weights::{CompactModel, network::{ChannelNet, Normalization, PAPER_ARCHITECTURE}};
//! let norm = Normalization { warp: msnet_weights::network::InputWarp::Linear, input_min: [0.0, -1.0, 0.0, 0.0], input_max: [1.0, 1.0, 3.2, 3.2], output_shift: -2.0, output_scale: 1.0 };
//! let net = ChannelNet { arch: PAPER_ARCHITECTURE, norm, params: vec![0.0; PAPER_ARCHITECTURE.parameter_count()] };
//! let model = CompactModel::new([net.clone(), net.clone(), net]).unwrap();
//! let bytes = model.encode();
//! assert_eq!(bytes.len(), 6636);
//! let back = CompactModel::decode(&bytes).unwrap();
//! assert!((back.eval([0.5, 0.0, 1.0, 1.0])[0] / (-2.0_f32).exp() - 1.0).abs() < 1e-6);
//! ```

pub mod format;
mod lanes;
pub mod network;
pub mod tanh;

use std::path::{Path, PathBuf};

use format::*;
use msnet_table::{Grid, Table};
use network::{Architecture, ChannelNet, INPUTS, InputWarp, Normalization};
use rayon::prelude::*;

/// Channels per model.
pub const CHANNELS: usize = 3;

/// Why bytes are not a weight file. Each rejection has its own variant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeightsError {
    #[error("bad magic {0:?}: not an msnet weight file")]
    BadMagic([u8; 4]),
    #[error("format version {0} is not supported (this reader knows version {FORMAT_VERSION})")]
    UnsupportedVersion(u16),
    #[error("truncated: {found} bytes, the header describes {expected}")]
    Truncated { expected: usize, found: usize },
    #[error("{extra} trailing bytes after the {expected} bytes the header describes")]
    TrailingBytes { expected: usize, extra: usize },
    #[error("unsupported architecture: {0}")]
    Architecture(ArchitectureError),
    #[error("parameter count {found} does not match the architecture, which needs {expected}")]
    ParameterCount { expected: usize, found: usize },
    #[error(
        "checksum mismatch: stored {stored:#010x}, computed {computed:#010x} (the file is damaged)"
    )]
    Checksum { stored: u32, computed: u32 },
    #[error("{what} is not finite ({value})")]
    NotFinite { what: String, value: f32 },
    #[error(
        "channel {channel}: {what} {value} is outside {range}: no float32 table has such a log-domain normalisation"
    )]
    Normalization {
        channel: &'static str,
        what: &'static str,
        value: f32,
        range: String,
    },
    #[error(
        "channel {channel}: input {input} range [{min}, {max}] makes the float32 input map overflow"
    )]
    InputMap {
        channel: &'static str,
        input: usize,
        min: f32,
        max: f32,
    },
}

/// ln of the smallest positive float32 (a subnormal): no table value's log lies below it.
pub const LN_J_MIN: f32 = -103.28;
/// ln of the largest float32: no table value's log lies above it.
pub const LN_J_MAX: f32 = 88.72;

/// A weight file's error with its path.
#[derive(Debug, thiserror::Error)]
pub enum WeightsFileError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Format { path: PathBuf, source: WeightsError },
}

/// The three channels' networks.
#[derive(Debug, Clone, PartialEq)]
pub struct CompactModel {
    pub channels: [ChannelNet; CHANNELS],
}

impl CompactModel {
    /// Check that the channels share an architecture, have the right parameter counts and finite values.
    pub fn new(channels: [ChannelNet; CHANNELS]) -> Result<Self, WeightsError> {
        let arch = channels[0].arch;
        for (c, net) in channels.iter().enumerate() {
            if net.arch != arch || net.norm.warp != channels[0].norm.warp {
                return Err(WeightsError::Architecture(
                    ArchitectureError::ChannelsDiffer(c),
                ));
            }
            check_architecture(arch)?;
            if net.params.len() != arch.parameter_count() {
                return Err(WeightsError::ParameterCount {
                    expected: arch.parameter_count(),
                    found: net.params.len(),
                });
            }
            check_finite(net, c)?;
            check_normalization(net, c)?;
        }
        Ok(Self { channels })
    }

    pub fn architecture(&self) -> Architecture {
        self.channels[0].arch
    }

    /// Parameters of all channels.
    pub fn parameter_count(&self) -> usize {
        CHANNELS * self.architecture().parameter_count()
    }

    /// J of every channel at raw (ρ, z, θ, φ).
    pub fn eval(&self, x: [f32; INPUTS]) -> [f32; CHANNELS] {
        std::array::from_fn(|c| self.channels[c].eval(x))
    }

    /// The file's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let arch = self.architecture();
        let mut b = Vec::with_capacity(encoded_len(arch));
        b.extend_from_slice(&MAGIC);
        b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        b.extend_from_slice(&ACTIVATION_TANH.to_le_bytes());
        b.extend_from_slice(&[
            CHANNELS as u8,
            INPUTS as u8,
            arch.hidden1 as u8,
            arch.hidden2 as u8,
            1,
            self.channels[0].norm.warp.code(),
            0,
            0,
        ]);
        b.extend_from_slice(&(self.parameter_count() as u32).to_le_bytes());
        for net in &self.channels {
            let n = &net.norm;
            for v in n
                .input_min
                .iter()
                .chain(&n.input_max)
                .chain([&n.output_shift, &n.output_scale])
            {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        for net in &self.channels {
            for v in &net.params {
                b.extend_from_slice(&v.to_le_bytes());
            }
        }
        let crc = crc32(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }

    /// Parse and validate a file's bytes. Sizes come from the header only after they are bounded, and the
    /// file length is checked against them before anything is allocated.
    pub fn decode(bytes: &[u8]) -> Result<Self, WeightsError> {
        if bytes.len() < 4 || bytes[..4] != MAGIC {
            let mut m = [0u8; 4];
            m[..bytes.len().min(4)].copy_from_slice(&bytes[..bytes.len().min(4)]);
            return Err(WeightsError::BadMagic(m));
        }
        if bytes.len() < HEADER_LEN {
            return Err(WeightsError::Truncated {
                expected: HEADER_LEN,
                found: bytes.len(),
            });
        }
        let version = u16::from_le_bytes([bytes[4], bytes[5]]);
        if version != FORMAT_VERSION {
            return Err(WeightsError::UnsupportedVersion(version));
        }
        let activation = u16::from_le_bytes([bytes[6], bytes[7]]);
        if activation != ACTIVATION_TANH {
            return Err(WeightsError::Architecture(ArchitectureError::Activation(
                activation,
            )));
        }
        let (channels, inputs, outputs) =
            (bytes[8] as usize, bytes[9] as usize, bytes[12] as usize);
        if (channels, inputs, outputs) != (CHANNELS, INPUTS, 1) {
            return Err(WeightsError::Architecture(ArchitectureError::Shape {
                channels,
                inputs,
                outputs,
            }));
        }
        let warp = InputWarp::from_code(bytes[13])
            .ok_or_else(|| WeightsError::Architecture(ArchitectureError::Warp(bytes[13])))?;
        if bytes[14] != 0 || bytes[15] != 0 {
            return Err(WeightsError::Architecture(ArchitectureError::Reserved));
        }
        let arch = Architecture {
            hidden1: bytes[10] as usize,
            hidden2: bytes[11] as usize,
        };
        check_architecture(arch)?;
        let count = u32::from_le_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]) as usize;
        let expected_count = CHANNELS * arch.parameter_count();
        if count != expected_count {
            return Err(WeightsError::ParameterCount {
                expected: expected_count,
                found: count,
            });
        }
        let expected_len = encoded_len(arch);
        if bytes.len() < expected_len {
            return Err(WeightsError::Truncated {
                expected: expected_len,
                found: bytes.len(),
            });
        }
        if bytes.len() > expected_len {
            return Err(WeightsError::TrailingBytes {
                expected: expected_len,
                extra: bytes.len() - expected_len,
            });
        }
        let body = &bytes[..expected_len - CHECKSUM_LEN];
        let c = &bytes[expected_len - 4..];
        let stored = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        let computed = crc32(body);
        if stored != computed {
            return Err(WeightsError::Checksum { stored, computed });
        }
        let floats: Vec<f32> = body[HEADER_LEN..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let (norms, params) = floats.split_at(CHANNELS * NORM_FLOATS);
        let per = arch.parameter_count();
        let nets: Vec<ChannelNet> = (0..CHANNELS)
            .map(|c| {
                let n = &norms[c * NORM_FLOATS..(c + 1) * NORM_FLOATS];
                let norm = Normalization {
                    warp,
                    input_min: [n[0], n[1], n[2], n[3]],
                    input_max: [n[4], n[5], n[6], n[7]],
                    output_shift: n[8],
                    output_scale: n[9],
                };
                ChannelNet {
                    arch,
                    norm,
                    params: params[c * per..(c + 1) * per].to_vec(),
                }
            })
            .collect();
        let [r, g, b]: [ChannelNet; CHANNELS] = match nets.try_into() {
            Ok(three) => three,
            Err(_) => unreachable!("the map above makes {CHANNELS} channels"),
        };
        Self::new([r, g, b])
    }

    /// Read a weight file (the current one of its set, when a training's write was interrupted after staging:
    /// [`msnet_artifacts::set`]).
    pub fn read(path: &Path) -> Result<Self, WeightsFileError> {
        let path = &msnet_artifacts::set::resolve(path, msnet_artifacts::sidecar::WEIGHTS_SET);
        let bytes = std::fs::read(path).map_err(|source| WeightsFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::decode(&bytes).map_err(|source| WeightsFileError::Format {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Write atomically.
    pub fn write(&self, path: &Path) -> Result<(), msnet_artifacts::ArtifactError> {
        msnet_artifacts::write_atomic(path, &self.encode())
    }
}

/// File size for an architecture.
pub fn encoded_len(arch: Architecture) -> usize {
    HEADER_LEN + 4 * (CHANNELS * NORM_FLOATS + CHANNELS * arch.parameter_count()) + CHECKSUM_LEN
}

/// What in a model's header or channels is not the architecture this crate evaluates.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArchitectureError {
    #[error("channel {0} differs from channel 0")]
    ChannelsDiffer(usize),
    #[error("activation code {0} (only {ACTIVATION_TANH} = tanh is defined)")]
    Activation(u16),
    #[error(
        "{channels} channels of {inputs} inputs and {outputs} outputs (expected {CHANNELS} of {INPUTS} -> 1)"
    )]
    Shape {
        channels: usize,
        inputs: usize,
        outputs: usize,
    },
    #[error("input warp code {0} is not defined")]
    Warp(u8),
    #[error("reserved header bytes 14-15 are not zero")]
    Reserved,
    #[error("{layer} has {units} hidden units (1..={MAX_HIDDEN} supported)")]
    HiddenUnits { layer: &'static str, units: usize },
    #[error("channel {channel}: input {input} range [{min}, {max}] is empty")]
    EmptyInputRange {
        channel: usize,
        input: usize,
        min: f32,
        max: f32,
    },
}

fn check_architecture(arch: Architecture) -> Result<(), WeightsError> {
    for (layer, units) in [("layer 1", arch.hidden1), ("layer 2", arch.hidden2)] {
        if units == 0 || units > MAX_HIDDEN {
            return Err(WeightsError::Architecture(ArchitectureError::HiddenUnits {
                layer,
                units,
            }));
        }
    }
    Ok(())
}

fn check_finite(net: &ChannelNet, c: usize) -> Result<(), WeightsError> {
    let name = ["R", "G", "B"][c];
    let n = &net.norm;
    for (what, v) in n
        .input_min
        .iter()
        .map(|v| ("input minimum", v))
        .chain(n.input_max.iter().map(|v| ("input maximum", v)))
        .chain([
            ("output shift", &n.output_shift),
            ("output scale", &n.output_scale),
        ])
    {
        if !v.is_finite() {
            return Err(WeightsError::NotFinite {
                what: format!("channel {name}: {what}"),
                value: *v,
            });
        }
    }
    if let Some(i) = net.params.iter().position(|v| !v.is_finite()) {
        return Err(WeightsError::NotFinite {
            what: format!("channel {name}: parameter {i}"),
            value: net.params[i],
        });
    }
    Ok(())
}

/// The output map `ln J = shift + scale · y` of a table of float32 values: the shift (the mean of ln J) lies in
/// [[`LN_J_MIN`], [`LN_J_MAX`]] and the scale (its spread) in (0, LN_J_MAX − LN_J_MIN]. A file outside these,
/// with a valid checksum, would make every J the clamp of the exponential (10³⁸) and the render infinite.
/// The input map must stay finite in float32 too.
fn check_normalization(net: &ChannelNet, c: usize) -> Result<(), WeightsError> {
    let channel = ["R", "G", "B"][c];
    let n = &net.norm;
    for i in 0..INPUTS {
        if !(n.input_max[i] > n.input_min[i]) {
            return Err(WeightsError::Architecture(
                ArchitectureError::EmptyInputRange {
                    channel: c,
                    input: i,
                    min: n.input_min[i],
                    max: n.input_max[i],
                },
            ));
        }
    }
    if !(LN_J_MIN..=LN_J_MAX).contains(&n.output_shift) {
        return Err(WeightsError::Normalization {
            channel,
            what: "output shift",
            value: n.output_shift,
            range: format!("[{LN_J_MIN}, {LN_J_MAX}]"),
        });
    }
    if !(n.output_scale > 0.0 && n.output_scale <= LN_J_MAX - LN_J_MIN) {
        return Err(WeightsError::Normalization {
            channel,
            what: "output scale",
            value: n.output_scale,
            range: format!("(0, {}]", LN_J_MAX - LN_J_MIN),
        });
    }
    if let Some(input) = n.non_finite_input_map() {
        return Err(WeightsError::InputMap {
            channel,
            input,
            min: n.input_min[input],
            max: n.input_max[input],
        });
    }
    Ok(())
}

/// Rebuild a table from the networks: each cell gets the networks' value at its centre ("extract the table from the
/// network"). The standard errors are zero: the networks carry none.
pub fn decode_to_table(model: &CompactModel, grids: &[Grid; CHANNELS]) -> Table {
    let mut table = Table::zeros(grids.clone());
    for (c, net) in model.channels.iter().enumerate() {
        let g = &grids[c];
        let [_, n_z, n_t, n_p] = g.shape();
        // The direction columns are the same for every spatial cell.
        let per_spatial = n_t * n_p;
        let theta: Vec<f32> = (0..per_spatial)
            .map(|d| g.theta.center(d / n_p) as f32)
            .collect();
        let phi: Vec<f32> = (0..per_spatial)
            .map(|d| g.phi.center(d % n_p) as f32)
            .collect();
        let (values, _) = table.channel_mut(c);
        values
            .par_chunks_mut(per_spatial)
            .enumerate()
            .for_each(|(cell, out)| {
                let rho = vec![g.rho.center(cell / n_z) as f32; per_spatial];
                let z = vec![g.z.center(cell % n_z) as f32; per_spatial];
                net.eval_batch([&rho, &z, &theta, &phi], out);
            });
    }
    table
}

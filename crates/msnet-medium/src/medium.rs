use crate::phase::HenyeyGreenstein;
pub use crate::rgb::Rgb;

/// Why a set of coefficients is not a medium.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MediumError {
    #[error("field {field}[{channel}]: value {value} is not finite")]
    NotFinite {
        field: &'static str,
        channel: usize,
        value: f64,
    },
    #[error("field {field}[{channel}]: negative value {value} (coefficients are non-negative)")]
    Negative {
        field: &'static str,
        channel: usize,
        value: f64,
    },
    #[error(
        "field g[{channel}]: {value} is outside the open interval (-1, 1) the Henyey-Greenstein phase function allows"
    )]
    AsymmetryOutOfRange { channel: usize, value: f64 },
}

/// A homogeneous medium: scattering and absorption coefficients (1/length, any unit) and the HG asymmetry,
/// per channel.
///
/// Zero extinction (σt = 0) is allowed and means vacuum in that channel: its albedo is defined as 0 and its mean free
/// path as infinity. Negative, NaN or infinite coefficients and |g| ≥ 1 are rejected by [`Medium::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Medium {
    sigma_s: Rgb,
    sigma_a: Rgb,
    g: Rgb,
}

/// A channel of a medium in optical units (σt = 1, lengths in mean free paths): all the table and the networks
/// need to know about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpticalMedium {
    pub albedo: f64,
    pub g: f64,
}

impl Medium {
    pub fn new(
        sigma_s: impl Into<Rgb>,
        sigma_a: impl Into<Rgb>,
        g: impl Into<Rgb>,
    ) -> Result<Self, MediumError> {
        let (sigma_s, sigma_a, g) = (sigma_s.into(), sigma_a.into(), g.into());
        for (field, values) in [("sigma_s", &sigma_s), ("sigma_a", &sigma_a)] {
            for (channel, &value) in values.iter().enumerate() {
                if !value.is_finite() {
                    return Err(MediumError::NotFinite {
                        field,
                        channel,
                        value,
                    });
                }
                if value < 0.0 {
                    return Err(MediumError::Negative {
                        field,
                        channel,
                        value,
                    });
                }
            }
        }
        for (channel, &value) in g.iter().enumerate() {
            HenyeyGreenstein::new(value)
                .map_err(|_| MediumError::AsymmetryOutOfRange { channel, value })?;
        }
        Ok(Self {
            sigma_s,
            sigma_a,
            g,
        })
    }

    pub fn sigma_s(&self) -> Rgb {
        self.sigma_s
    }

    pub fn sigma_a(&self) -> Rgb {
        self.sigma_a
    }

    pub fn g(&self) -> Rgb {
        self.g
    }

    /// Extinction σt = σs + σa.
    pub fn sigma_t(&self) -> Rgb {
        self.sigma_s + self.sigma_a
    }

    /// Single-scattering albedo σs/σt; 0 in a channel with σt = 0.
    pub fn albedo(&self) -> Rgb {
        let sigma_t = self.sigma_t();
        Rgb::from_fn(|c| {
            if sigma_t[c] > 0.0 {
                self.sigma_s[c] / sigma_t[c]
            } else {
                0.0
            }
        })
    }

    /// Mean free path 1/σt; infinite in a channel with σt = 0.
    pub fn mean_free_path(&self) -> Rgb {
        self.sigma_t()
            .map(|s| if s > 0.0 { 1.0 / s } else { f64::INFINITY })
    }

    /// Channel `c` in optical units.
    pub fn optical(&self, c: usize) -> OpticalMedium {
        OpticalMedium {
            albedo: self.albedo()[c],
            g: self.g[c],
        }
    }

    /// The phase function of channel `c`.
    pub fn phase(&self, c: usize) -> HenyeyGreenstein {
        HenyeyGreenstein::new(self.g[c]).expect("g was validated by Medium::new")
    }

    /// The same medium with coefficients multiplied by `factor` (a change of length unit: coefficients given per mm
    /// become per scene unit with `factor` = millimetres per scene unit).
    pub fn scaled(&self, factor: f64) -> Result<Self, MediumError> {
        Self::new(self.sigma_s * factor, self.sigma_a * factor, self.g)
    }

    /// True when all three channels share one asymmetry, so one random walk can serve all of them.
    pub fn shares_g(&self) -> bool {
        self.g[0] == self.g[1] && self.g[1] == self.g[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_quantities() {
        let m = Medium::new([2.55, 3.21, 3.77], [0.0011, 0.0024, 0.014], [0.0; 3]).unwrap();
        assert!((m.sigma_t()[0] - 2.5511).abs() < 1e-12);
        assert!((m.albedo()[0] - 2.55 / 2.5511).abs() < 1e-12);
        assert!((m.mean_free_path()[2] - 1.0 / 3.784).abs() < 1e-12);
        let s = m.scaled(10.0).unwrap();
        assert!((s.sigma_t()[1] - 32.124).abs() < 1e-9);
        for (a, b) in s.albedo().iter().zip(m.albedo()) {
            assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn vacuum_channel_has_zero_albedo_and_infinite_mfp() {
        let m = Medium::new([0.0, 1.0, 0.0], [0.0, 0.0, 2.0], [0.0; 3]).unwrap();
        assert_eq!(m.albedo(), [0.0, 1.0, 0.0]);
        assert_eq!(m.mean_free_path()[0], f64::INFINITY);
    }

    #[test]
    fn rejects_bad_coefficients() {
        let e = Medium::new([1.0, -0.1, 1.0], [0.0; 3], [0.0; 3]).unwrap_err();
        assert_eq!(
            e,
            MediumError::Negative {
                field: "sigma_s",
                channel: 1,
                value: -0.1
            }
        );
        assert!(matches!(
            Medium::new([1.0; 3], [f64::NAN, 0.0, 0.0], [0.0; 3]),
            Err(MediumError::NotFinite {
                field: "sigma_a",
                ..
            })
        ));
        assert!(matches!(
            Medium::new([1.0; 3], [0.0; 3], [0.0, 0.0, 1.0]),
            Err(MediumError::AsymmetryOutOfRange { channel: 2, .. })
        ));
        assert!(matches!(
            Medium::new([1.0; 3], [0.0; 3], [-1.5, 0.0, 0.0]),
            Err(MediumError::AsymmetryOutOfRange { channel: 0, .. })
        ));
        assert!(matches!(
            Medium::new([1.0; 3], [0.0; 3], [f64::NAN, 0.0, 0.0]),
            Err(MediumError::AsymmetryOutOfRange { .. })
        ));
        assert!(Medium::new([f64::INFINITY, 1.0, 1.0], [0.0; 3], [0.0; 3]).is_err());
    }
}

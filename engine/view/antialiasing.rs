//! Anti-aliasing of the real-time frame: the multisample count of the lighting's colour and
//! depth, how the samples are resolved, and the material-side methods that need no extra
//! samples (alpha to coverage, specular anti-aliasing). The lighting pass, the sky and mirror
//! passes and the lit renderer agree on these; shadow maps and probe captures stay
//! single-sampled.

use crate::vk::DeviceInfo;

/// How a multisampled lighting image becomes one sample per pixel (always in linear HDR, before
/// the display transform).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Resolve {
    /// The box filter: each pixel the mean of its samples (the hardware resolve of the
    /// rendering's resolve attachment).
    #[default]
    Box,
    /// Each sample weighted by 1 / (1 + luminance) before averaging and the weight divided out
    /// after (Karis 2014, "High-quality temporal supersampling"): an edge between a highlight far
    /// above white and a dark surface resolves to what the display transform would show of a box
    /// filter in display space, instead of aliasing through the tonemap. A shader pass reading
    /// the samples.
    Tonemapped,
}

/// Anti-aliasing settings of a lit frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Antialiasing {
    /// Samples per pixel of the lighting's colour and depth (1: no multisampling). Must be one of
    /// [`DeviceInfo::msaa_sample_counts`].
    ///
    /// Default: `1`.
    pub msaa: u32,
    /// How the samples are resolved (with `msaa` > 1).
    ///
    /// Default: `Resolve::Box`.
    pub resolve: Resolve,
    /// Alpha to coverage for alpha-tested (glTF MASK) materials when `msaa` > 1: the alpha,
    /// sharpened to the pixel's footprint, sets how many of the pixel's samples the fragment
    /// covers (rounded to the nearest count, through the shader's sample mask), instead of the
    /// all-or-nothing alpha test.
    ///
    /// Default: `true`.
    pub alpha_to_coverage: bool,
    /// Specular anti-aliasing: the roughness widened by the shading normal's screen-space
    /// variance (Tokuyoshi and Kaplanyan 2019), against normal-map and geometric specular
    /// aliasing, at any sample count.
    ///
    /// Default: `false`.
    pub specular_aa: bool,
    /// Per-sample shading (the fragment shader runs for every covered sample): the expensive
    /// reference multisampling approximates. Needs `msaa` > 1 and the device's
    /// `sampleRateShading`.
    ///
    /// Default: `false`.
    pub sample_shading: bool,
}

/// Multisampling's quality knob (`texmap::quality`): samples per pixel (a count the device lacks
/// is skipped by the calibrator). The reference is 4, the count every device supports.
pub const MSAA_QUALITY: crate::knobs::Technique = crate::knobs::Technique {
    name: "msaa",
    knobs: &[crate::knobs::Knob {
        flag: "msaa",
        values: &["1", "2"],
        reference: "4",
        passes: &[],
    }],
};

impl Default for Antialiasing {
    fn default() -> Self {
        Self {
            msaa: 1,
            resolve: Resolve::Box,
            alpha_to_coverage: true,
            specular_aa: false,
            sample_shading: false,
        }
    }
}

impl Antialiasing {
    /// Whether the lighting draws into multisampled images.
    pub fn multisampled(&self) -> bool {
        self.msaa > 1
    }

    /// Whether alpha-tested materials draw with alpha to coverage.
    pub fn coverage(&self) -> bool {
        self.alpha_to_coverage && self.multisampled()
    }

    /// The single-sampled settings of the same frame's other views (probe captures): the
    /// material-side methods stay, the samples go.
    pub fn single_sampled(self) -> Self {
        Self {
            msaa: 1,
            sample_shading: false,
            ..self
        }
    }

    /// Checks the settings against the device: a sample count it supports for colour and depth
    /// attachments, per-sample shading only where it exists. The error names what the device
    /// offers.
    pub fn validate(&self, info: &DeviceInfo) -> crate::Result<()> {
        let counts = info.msaa_sample_counts();
        if !counts.contains(&self.msaa) {
            return Err(crate::Error::Unsupported(format!(
                "--msaa {}: {} supports {} sample(s) per pixel for colour and depth attachments",
                self.msaa,
                info.name,
                counts.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
            )));
        }
        if self.sample_shading && !info.features.sample_rate_shading {
            return Err(crate::Error::Unsupported(format!(
                "--sample-shading: {} lacks the sampleRateShading feature",
                info.name
            )));
        }
        if self.sample_shading && !self.multisampled() {
            return Err(crate::Error::Invalid(
                "--sample-shading shades every sample of a multisampled frame: add --msaa 2, 4 or 8".into(),
            ));
        }
        Ok(())
    }

    /// The pipeline multisample state of the lighting's draws. Alpha to coverage is the
    /// shader's (it writes the sample mask), not the pipeline's, whose alpha-to-mask mapping
    /// differs between implementations.
    pub fn pipeline_state(&self) -> crate::vk::Multisample {
        crate::vk::Multisample {
            samples: self.msaa.max(1),
            alpha_to_coverage: false,
            sample_shading: self.sample_shading && self.multisampled(),
        }
    }
}

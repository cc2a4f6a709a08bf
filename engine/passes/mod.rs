//! One module per technique, each adding its passes to a [`crate::graph::RenderGraph`].
#![forbid(unsafe_code)]

pub mod accumulate;
pub mod forward;
pub mod lit;
pub mod readback;
pub mod shadow;
pub mod tonemap;

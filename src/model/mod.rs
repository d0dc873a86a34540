//! The model: the Phong illumination model exactly as taught, scalar and without SIMD. Every
//! later stage computes what these files define.
//!
//! In reading order: the shading vectors, the normals, the lighting equation, and the rule
//! that turns a color into 8 bits.

pub mod vectors;
pub mod normals;
pub mod lighting;
pub mod color;

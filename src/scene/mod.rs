//! The scene: what is drawn. The camera ([`camera`]), the meshes ([`mesh`]: OBJ files and
//! generators), and the scene file's types ([`Scene`] and its parts) with their parser.
//!
//! In reading order: the camera and the meshes, then the types that hold them, then the
//! parser that builds those types from a file.

pub mod file;
pub mod camera;
pub mod mesh;
mod types;
pub mod animation;
mod parse;

pub use types::*;

//! The scene: what is drawn. The camera ([`camera`]), the meshes ([`mesh`]: OBJ files and
//! generators), the scene file's types ([`Scene`] and its parts), its [`animation`] (the
//! scene at each frame), and their parser.
//!
//! In reading order: the camera and the meshes, then the types that hold them, then the
//! animation of their values, then the parser that builds all of them from a file.

pub mod file;
pub mod camera;
pub mod mesh;
pub mod formula;
mod types;
pub mod animation;
mod parse;

pub use types::*;

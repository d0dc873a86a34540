//! The pipeline, in frame order: one triangle's path through the files below.
//!
//! - [`fixed`]: the one fixed-point format of screen coordinates (8 sub-pixel bits);
//! - [`samples`]: where a pixel's samples lie (1, 4, 8 or 16: the standard patterns);
//! - [`volume`]: the view volume (near and far planes, guard band) and outcodes;
//! - [`tiles`]: the frame's tile grid and the per-tile bins that setup fills;
//! - [`vertex`]: transform and project every vertex, with its clip outcode;
//! - [`clip`]: clip triangles that cross the near or far plane or the guard band;
//! - [`setup`]: snap to fixed point, edge equations, culling, the fill rule, binning;
//! - [`raster`]: per tile, coverage and depth, keeping a triangle id per pixel;
//! - [`resolve`]: each pixel's attributes from its triangle's perspective-correct planes;
//! - [`shade`]: the lighting equation on 8 or 16 lanes;
//! - [`multisample`]: a multisampled pixel's color, the mean of its samples' triangles;
//! - [`framebuffer`]: the tiles as 8-bit RGB rows, and PNG output;
//! - [`crop`]: windows of the image rendered alone (render farms), and their merge;
//! - [`render`]: the frame that runs these stages over the tiles in parallel.

pub mod fixed;
pub mod samples;
pub mod volume;
pub mod tiles;
pub mod vertex;
pub mod clip;
pub mod setup;
pub mod raster;
pub mod resolve;
pub mod shade;
pub mod multisample;
pub mod framebuffer;
pub mod crop;
pub mod render;

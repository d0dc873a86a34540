//! The integration tests: one binary, one module per topic, the shared helpers in
//! [`common`].

mod common;

mod animation;
mod cli;
mod core_props;
mod diagram;
mod explain;
mod faces;
mod farm;
mod formula;
mod hardening;
mod hidden_faces;
mod kernel;
mod mesh;
mod multisample;
mod overlay;
mod render;
mod scene_props;

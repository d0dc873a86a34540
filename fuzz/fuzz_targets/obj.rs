//! The OBJ parser on any text, in each normals mode: a valid mesh or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use specula::mesh::NormalsMode;
use specula::mesh::obj::parse_obj;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for mode in [NormalsMode::Auto, NormalsMode::Smooth, NormalsMode::Flat] {
        if let Ok(mesh) = parse_obj(text, mode) {
            // What the parser returns is a mesh every later stage accepts.
            assert_eq!(mesh.validate(), Ok(()));
        }
    }
});

//! The scene parser on any text: it returns a scene or an error, never panics. Mesh paths
//! resolve against an empty directory, so only generated meshes and absolute paths load.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let base = std::env::temp_dir().join("specula-fuzz-empty");
    let _ = std::fs::create_dir_all(&base);
    if let Err(e) = specula::scene::Scene::parse(text, "fuzz.toml", &base) {
        // Every error message names the file.
        assert!(e.to_string().contains("fuzz.toml"), "{e}");
    }
});

//! The scene parser on any text: it returns a scene (with its animation, whose frames are
//! scenes) or an error, never panics. Mesh paths
//! resolve against an empty directory, so only generated meshes and absolute paths load.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let base = std::env::temp_dir().join("specula-fuzz-empty");
    let _ = std::fs::create_dir_all(&base);
    match specula::scene::animation::Animation::parse(text, "fuzz.toml", &base) {
        // Every error message names the file.
        Err(e) => assert!(e.to_string().contains("fuzz.toml"), "{e}"),
        // Every frame was checked when loaded: the first, middle and last frames are scenes.
        Ok(a) => {
            let n = a.frames();
            for f in [0, n / 2, n - 1] {
                if let Err(e) = a.frame(f) {
                    panic!("frame {f} of {n}: {e}");
                }
            }
        }
    }
});

//! The formula language on any text: it parses to a formula or an error with a position in
//! the text, and evaluating and differentiating a parsed formula never panics; a small
//! implicit and parametric surface from it builds or fails with an error naming the file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use specula::scene::formula::expr::Formula;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for vars in [&["x", "y", "z"][..], &["u", "v"][..]] {
        match Formula::parse(text, vars) {
            Ok(f) => {
                for p in [[0.0, 0.0, 0.0], [0.5, -1.5, 2.0], [-3.0, 1e-9, 7.0]] {
                    let _ = f.eval(&p[..vars.len()]);
                    let _ = f.undefined_at(&p[..vars.len()]);
                    for var in 0..vars.len() {
                        if let Ok(d) = f.derivative(var) {
                            let _ = d.eval(&p[..vars.len()]);
                        }
                    }
                }
            }
            Err(e) => assert!(
                e.position >= 1 && e.position <= text.chars().count() + 1,
                "{e}"
            ),
        }
    }
    // The whole path through the scene parser, for text that is a TOML basic string.
    if text
        .chars()
        .any(|c| c == '"' || c == '\\' || c.is_control())
    {
        return;
    }
    for mesh in [
        format!("{{ implicit = {{ f = \"{text}\", resolution = 5 }} }}"),
        format!("{{ parametric = {{ x = \"{text}\", y = \"u\", z = \"v\", segments = [4, 3] }} }}"),
    ] {
        let scene = format!("[[objects]]\nmesh = {mesh}\nnormals = \"flat\"\n");
        if let Err(e) = specula::scene::Scene::parse(&scene, "fuzz.toml", std::path::Path::new("."))
        {
            assert!(e.to_string().contains("fuzz.toml"), "{e}");
        }
    }
});

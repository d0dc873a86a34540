//! Bad scene files never panic: property tests that mutate the example scenes (numbers
//! replaced by extremes, NaN, wrong types; lines deleted, duplicated or swapped) and check
//! that each mutant either fails to load with an error that names the file, or loads and
//! renders (with its overlays, as `specula render` does) to a frame of the scene's size.

use std::path::Path;

use proptest::prelude::*;
use specula::overlay::draw_overlays;
use specula::render::Kernel;
use specula::render::{StageTimes, prepare};
use specula::scene::Scene;

/// Values a mutation puts in place of a number or of a whole value.
const VALUES: [&str; 26] = [
    "0",
    "-1",
    "1e39",
    "-1e39",
    "nan",
    "inf",
    "-inf",
    "1e-45",
    "99999999999",
    "-0.0",
    "\"x\"",
    "true",
    "[]",
    "[1, 2]",
    "[nan, nan, nan]",
    "[0, 0, 0]",
    "[1e30, 1e30, 1e30]",
    "{}",
    "65536",
    "16385",
    "3000",
    "0.5",
    "3",
    "-3",
    "\"\"",
    "1e-30",
];

/// One edit of a scene's text: what kind, at which line, which number in it, which value.
#[derive(Clone, Copy, Debug)]
struct Edit {
    kind: u8,
    line: usize,
    token: usize,
    value: usize,
}

/// The byte ranges of the numbers in `line` (a digit, optionally after a `-`, and the
/// digits, signs, dots and exponents that follow).
fn numbers(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if !starts {
            i += 1;
            continue;
        }
        let start = i;
        i += 1;
        while i < b.len() && (b[i].is_ascii_digit() || b".eE+-".contains(&b[i])) {
            i += 1;
        }
        out.push((start, i));
    }
    out
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    for e in edits {
        if lines.is_empty() {
            break;
        }
        let i = e.line % lines.len();
        let value = VALUES[e.value % VALUES.len()];
        match e.kind % 5 {
            0 | 1 => {
                let n = numbers(&lines[i]);
                if !n.is_empty() {
                    let (a, b) = n[e.token % n.len()];
                    lines[i].replace_range(a..b, value);
                }
            }
            2 => {
                lines.remove(i);
            }
            3 => {
                let copy = lines[e.token % lines.len()].clone();
                lines.insert(i, copy);
            }
            _ => {
                if let Some(eq) = lines[i].find('=') {
                    lines[i].replace_range(eq + 1.., &format!(" {value}"));
                } else {
                    let j = e.token % lines.len();
                    lines.swap(i, j);
                }
            }
        }
    }
    lines.join("\n")
}

fn edit() -> impl Strategy<Value = Edit> {
    (any::<u8>(), any::<usize>(), any::<usize>(), any::<usize>()).prop_map(
        |(kind, line, token, value)| Edit {
            kind,
            line,
            token,
            value,
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn mutated_example_scenes_load_or_fail_cleanly(
        which in any::<usize>(),
        edits in prop::collection::vec(edit(), 1..4),
    ) {
        let examples = crate::common::example_scenes();
        let path = &examples[which % examples.len()];
        let text = apply(&std::fs::read_to_string(path).unwrap(), &edits);
        let name = "mutant.toml";
        let base = path.parent().unwrap_or(Path::new("."));
        match Scene::parse(&text, name, base) {
            Err(e) => {
                let message = e.to_string();
                prop_assert!(message.starts_with(name), "the error names the file: {message}");
            }
            Ok(mut scene) => {
                // Small frames keep the test fast; overlays keep their own pixels and may
                // then fall outside the image, which must be an error, not a panic.
                let (w, h) = (scene.image.width.min(96), scene.image.height.min(72));
                scene.set_size(Some(w), Some(h)).unwrap();
                let frame = crate::common::render_default(&scene);
                prop_assert_eq!(
                    (frame.image.grid().width, frame.image.grid().height),
                    (w as usize, h as usize)
                );
                if !scene.overlays.is_empty() {
                    let mut image = frame.image.to_framebuffer();
                    let prepared = prepare(&scene, Kernel::Simd, &mut StageTimes::default());
                    let _ = draw_overlays(&scene, &prepared, Kernel::Simd, &mut image);
                }
            }
        }
    }
}

#[test]
fn the_mutations_change_numbers_lines_and_values() {
    let text = "a = 1.5\nb = [2, -3e4]\nc = \"s\"";
    assert_eq!(numbers("b = [2, -3e4]"), vec![(5, 6), (8, 12)]);
    let at = |kind, line, token, value| Edit {
        kind,
        line,
        token,
        value,
    };
    assert_eq!(
        apply(text, &[at(0, 1, 1, 4)]),
        "a = 1.5\nb = [2, nan]\nc = \"s\""
    );
    assert_eq!(apply(text, &[at(2, 0, 0, 0)]), "b = [2, -3e4]\nc = \"s\"");
    assert_eq!(
        apply(text, &[at(3, 0, 2, 0)]),
        "c = \"s\"\na = 1.5\nb = [2, -3e4]\nc = \"s\""
    );
    assert_eq!(
        apply(text, &[at(4, 2, 0, 11)]),
        "a = 1.5\nb = [2, -3e4]\nc = true"
    );
}

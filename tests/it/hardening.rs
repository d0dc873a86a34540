//! Inputs that are not files, and writes that are killed: a clear error or an untouched
//! output, never a hang, a crash or a half-written file.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{specula, stderr, temp_dir, write};

/// Runs `specula args` with a deadline: an input that is not a regular file must fail fast,
/// not block on a read that never ends.
fn run_with_deadline(args: &[&str]) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_specula"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run specula");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("specula {args:?} still running after 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

#[test]
fn devices_and_fifos_are_errors_not_endless_reads() {
    let dir = temp_dir("hardening-devices");
    let out = dir.join("o.png");
    let out_s = out.to_str().unwrap();
    let fifo = dir.join("pipe.obj");
    let have_fifo = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    let mut cases = vec![("/dev/zero".to_string(), "/dev/zero")];
    if have_fifo {
        cases.push((fifo.display().to_string(), "pipe.obj"));
    }
    for (mesh, shown) in &cases {
        let scene = write(&dir, "s.toml", &format!("[[objects]]\nmesh = \"{mesh}\"\n"));
        let o = run_with_deadline(&["render", scene.to_str().unwrap(), "-o", out_s]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{mesh}: {err}");
        assert!(
            err.contains("s.toml:2:") && err.contains(shown) && err.contains("not a regular file"),
            "{mesh}: {err}"
        );
        assert!(!out.exists());
    }
    // A scene path that is a device.
    let o = run_with_deadline(&["render", "/dev/zero", "-o", out_s]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("/dev/zero") && err.contains("not a regular file"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// The entries of `dir` other than `keep`.
fn others(dir: &Path, keep: &str) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != keep)
        .collect()
}

/// `specula render -o out --width W --height H` (the default scene).
fn render_to(out: &Path, (width, height): (u32, u32)) -> std::process::Output {
    let (w, h) = (width.to_string(), height.to_string());
    specula(&[
        "render",
        "-o",
        out.to_str().unwrap(),
        "--width",
        &w,
        "--height",
        &h,
    ])
}

/// Whether process `pid` has a file open in `dir` (its output being written).
fn writing_in(pid: u32, dir: &Path) -> bool {
    let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else {
        return false;
    };
    fds.filter_map(Result::ok)
        .filter_map(|fd| std::fs::read_link(fd.path()).ok())
        .any(|target| target.starts_with(dir))
}

#[cfg(target_os = "linux")]
#[test]
fn a_render_killed_mid_write_leaves_the_old_file_and_nothing_else() {
    let dir = temp_dir("hardening-kill");
    let out = dir.join("big.png");
    std::fs::write(&out, b"the previous render").unwrap();
    // A large image: its PNG takes long enough to encode that the write can be caught.
    let mut child = Command::new(env!("CARGO_BIN_EXE_specula"))
        .args([
            "render",
            "-o",
            out.to_str().unwrap(),
            "--width",
            "6000",
            "--height",
            "6000",
        ])
        .args(["--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("run specula");
    let start = Instant::now();
    let caught = loop {
        if writing_in(child.id(), &dir) {
            break true;
        }
        if child.try_wait().unwrap().is_some() || start.elapsed() > Duration::from_secs(60) {
            break false;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    child.kill().unwrap(); // SIGKILL
    let _ = child.wait();
    assert!(
        caught,
        "the render ended before its output was being written"
    );
    assert_eq!(std::fs::read(&out).unwrap(), b"the previous render");
    assert_eq!(others(&dir, "big.png"), Vec::<String>::new(), "left behind");
    // An uninterrupted render replaces the file.
    let o = render_to(&out, (64, 48));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read(&out).unwrap().starts_with(b"\x89PNG"));
    assert_eq!(others(&dir, "big.png"), Vec::<String>::new());
    std::fs::remove_dir_all(dir).unwrap();
}

/// An output that names a named pipe (or a device, such as `/dev/null`) is written into, not
/// replaced: renaming a finished file over it would leave a regular file in its place, and
/// as root that breaks the system's `/dev/null` for every later reader.
#[cfg(target_os = "linux")]
#[test]
fn an_output_that_is_a_pipe_is_written_into_not_replaced() {
    use rustix::fs::{CWD, FileType, Mode, mknodat};
    use std::io::Read as _;
    use std::os::unix::fs::FileTypeExt as _;
    let dir = temp_dir("hardening-fifo");
    let fifo = dir.join("out.png");
    mknodat(CWD, &fifo, FileType::Fifo, Mode::from_raw_mode(0o600), 0).expect("mkfifo");
    // The reader opens the pipe before the render does, and reads until the render closes it.
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            std::fs::File::open(fifo)
                .unwrap()
                .read_to_end(&mut bytes)
                .unwrap();
            bytes
        })
    };
    let o = run_with_deadline(&[
        "render",
        "-o",
        fifo.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "48",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // (Checked before joining: had the pipe been replaced, the reader would wait forever.)
    let kind = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(kind.is_fifo(), "the pipe was replaced by {kind:?}");
    let bytes = reader.join().unwrap();
    let png = image::load_from_memory(&bytes).expect("a PNG came through the pipe");
    assert_eq!((png.width(), png.height()), (64, 48));
    assert_eq!(others(&dir, "out.png"), Vec::<String>::new(), "left behind");
    std::fs::remove_dir_all(dir).unwrap();
}

/// An output that is a symbolic link stays a link: the file it points to gets the image,
/// whether it is there yet or not.
#[cfg(unix)]
#[test]
fn an_output_that_is_a_link_keeps_the_link_and_replaces_its_file() {
    let dir = temp_dir("hardening-link");
    let (file, link) = (dir.join("frame.png"), dir.join("latest.png"));
    std::fs::write(&file, b"the previous render").unwrap();
    std::os::unix::fs::symlink("frame.png", &link).unwrap();
    for name in ["latest.png", "frame.png"] {
        let o = render_to(&dir.join(name), (64, 48));
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(
            std::fs::symlink_metadata(&link).unwrap().is_symlink(),
            "{name}"
        );
        let png = image::open(&file).expect("the link's file is the PNG");
        assert_eq!((png.width(), png.height()), (64, 48), "{name}");
    }
    let mut names = others(&dir, "");
    names.sort();
    assert_eq!(names, ["frame.png", "latest.png"], "left behind");
    // A link to a file not yet there: the render creates the file, and the link stays.
    std::fs::remove_file(&file).unwrap();
    let o = render_to(&link, (8, 8));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
    assert_eq!(image::open(&file).expect("created").width(), 8);
    std::fs::remove_dir_all(dir).unwrap();
}

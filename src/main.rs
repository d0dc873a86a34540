fn main() {
    eprintln!("specula: the renderer is not built yet");
    std::process::exit(2);
}

fn main() {
    eprintln!("flexsa: not yet implemented");
    std::process::exit(1);
}

include!("../../build/python_rpath.rs");

fn main() {
    python_rpath();
}

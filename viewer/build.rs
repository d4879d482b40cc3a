include!("../build/python_rpath.rs");

fn main() {
    python_rpath();
    println!("cargo:rerun-if-changed=../python/dexlfd_py/viewer.py");
}

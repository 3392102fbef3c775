//! Compiles the C shim that implements the FMU's variadic logger callback
//! (see csrc/logger.c for why it has to be C).

fn main() {
    println!("cargo:rerun-if-changed=csrc/logger.c");
    cc::Build::new()
        .file("csrc/logger.c")
        .warnings(true)
        .compile("fmi_import_logger");
}

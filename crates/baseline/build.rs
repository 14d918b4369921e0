fn main() {
    println!("cargo:rerun-if-changed=c/fig5.c");
    cc::Build::new().file("c/fig5.c").opt_level(2).flag_if_supported("-fno-fast-math").compile("omnitrack_fig5_c");
}

//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};

/// Writes a 3 x 3 x 3 cube of touching spheres of 20 um (x y z in metres, one per line) to
/// `dir/cube.xyz`: a tiny aggregate for whole coupled runs.
#[allow(dead_code)]
pub fn write_cube(dir: &Path) -> PathBuf {
    let d = 20e-6;
    let mut s = String::from("# 27 touching spheres, x y z in metres\n");
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                s.push_str(&format!(
                    "{:e} {:e} {:e}\n",
                    i as f64 * d,
                    j as f64 * d,
                    k as f64 * d
                ));
            }
        }
    }
    let p = dir.join("cube.xyz");
    std::fs::write(&p, s).unwrap();
    p
}

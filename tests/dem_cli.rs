//! The `gtab pack` and `gtab bench dem` commands: JSON keys and input errors.

use std::process::Command;

fn gtab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gtab"))
}

#[test]
fn pack_rejects_bad_input_with_exit_code_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = gtab()
        .args([
            "pack",
            "--particles",
            "100",
            "--diameter=-1",
            "--density",
            "2650",
            "--hamaker",
            "1e-20",
            "--out",
        ])
        .arg(dir.path().join("a.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("diameter") && err.contains("0 < d_p < 1 m"),
        "{err}"
    );
}

#[test]
fn bench_dem_prints_its_json_keys_for_an_xyz_aggregate() {
    let dir = tempfile::tempdir().unwrap();
    let xyz = dir.path().join("a.xyz");
    // A 3 x 3 x 3 simple cubic block of touching 20 um spheres.
    let mut text = String::from("# x y z (m)\n");
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                text += &format!(
                    "{} {} {}\n",
                    i as f64 * 19.99e-6,
                    j as f64 * 19.99e-6,
                    k as f64 * 19.99e-6
                );
            }
        }
    }
    std::fs::write(&xyz, text).unwrap();
    let out = gtab()
        .args([
            "bench",
            "dem",
            "--steps",
            "20",
            "--threads",
            "1",
            "--json",
            "--aggregate",
        ])
        .arg(&xyz)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["particles"], 27);
    assert!(v["particle_sub_steps_per_second"].as_f64().unwrap() > 0.0);
    // 54 face contacts in the block, each within s_max: 2 pairs per particle; plus the face
    // diagonals at 1.414 d > 1.25 d do not count.
    assert!(
        (v["pairs_per_particle"].as_f64().unwrap() - 2.0).abs() < 1e-12,
        "{v}"
    );
    // A bad line is reported with its number.
    std::fs::write(&xyz, "0 0 0\n1e-5 2e-5\n").unwrap();
    let out = gtab()
        .args(["bench", "dem", "--aggregate"])
        .arg(&xyz)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 2"), "{err}");
}

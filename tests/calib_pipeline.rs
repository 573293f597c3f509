//! `gtab pipeline` end to end on a campaign of model-made cases: sweep, calibration, figures.

use std::process::Command;

#[test]
fn pipeline_runs_sweep_calibration_and_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let campaign = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/calibration/campaigns/model_paper_grid.toml"
    );
    let out = tmp.path().join("p");
    let o = Command::new(env!("CARGO_BIN_EXE_gtab"))
        .args([
            "pipeline",
            "--campaign",
            campaign,
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["n_cases"], 42);
    for k in [
        "c_f",
        "c_k",
        "c_d",
        "c_b",
        "c_f_over_c_b",
        "c_f_over_c_b_uncertainty",
        "loss",
    ] {
        assert!(j[k].is_number(), "{k}");
    }
    // The combination the over-damped data determine comes back within 5 % of the paper's.
    let ad_c = j["c_f_over_c_k_c_b"].as_f64().unwrap();
    assert!((ad_c / 4000.0 - 1.0).abs() < 0.05, "{ad_c}");
    let fit = gtab::model::Coefficients::load(&out.join("fit.toml")).unwrap();
    assert_eq!(fit.c_b, 1.0);
    let plots: Vec<String> = j["plots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    assert_eq!(plots.len(), 8, "{plots:?}");
    for p in plots.iter().filter(|p| p.ends_with(".png")) {
        let bytes = std::fs::read(p).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let mut r = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (1200, 750));
    }
    for p in plots.iter().filter(|p| p.ends_with(".svg")) {
        let s = std::fs::read_to_string(p).unwrap();
        assert!(
            s.contains("<svg") && s.trim_end().ends_with("</svg>"),
            "{p}"
        );
    }
}

//! The example case files parse and validate, and bad case files are rejected with the key named.

use gtab::dns::run::case::Case;

#[test]
fn example_case_files_are_valid() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("calibration/cases");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let c = Case::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            if let Some(f) = &c.aggregate.file {
                assert!(
                    f.exists(),
                    "{}: aggregate file {} missing",
                    p.display(),
                    f.display()
                );
            }
            count += 1;
        }
    }
    assert!(count >= 3);
    let d = Case::default_small();
    assert_eq!((d.grid(), d.aggregate.particles()), (32, 682));
}

#[test]
fn bad_case_files_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(
        &p,
        "preset = \"re30\"\n[particle]\nadhesion_number = 1\n[coupling]\nfilter_width = 8\n",
    )
    .unwrap();
    let e = Case::load(&p).unwrap_err().to_string();
    assert!(e.contains("filter_width") && e.contains("bad.toml"), "{e}");
    std::fs::write(
        &p,
        "[particle]\nhamaker = 1e-20\n[protocol]\nend_tau_f = -1\n",
    )
    .unwrap();
    let e = Case::load(&p).unwrap_err().to_string();
    assert!(e.contains("protocol.end_tau_f") && e.contains("-1"), "{e}");
}

#[test]
fn every_simulate_campaign_expands_to_valid_case_files() {
    use gtab::calibrate::campaign::{Campaign, Runner};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("calibration/campaigns");
    let mut cases = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let c = Campaign::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        if c.runner != Runner::Simulate {
            continue;
        }
        for spec in c.expand() {
            let text = toml::to_string(&spec.table).unwrap();
            let case = Case::from_toml(&text, &spec.name)
                .unwrap_or_else(|e| panic!("{} case {}: {e}", p.display(), spec.name));
            // the campaigns rely on built-in aggregates, not on packing
            assert!(
                case.aggregate.builtin_text().is_some(),
                "{} case {}: no built-in aggregate",
                p.display(),
                spec.name
            );
            // and their aggregates agree with the case (d_p, N_p of D/d_p, overlaps, one cluster)
            gtab::dns::run::load_aggregate(&case)
                .unwrap_or_else(|e| panic!("{} case {}: {e}", p.display(), spec.name));
            cases += 1;
        }
    }
    // default (9) + regime map (12) + table 1 (42)
    assert!(cases >= 63, "{cases}");
}

//! `aeirl report --versus AXIS`: the scaled score against a numeric grid axis (issue 41's number of
//! demonstrations), from run folders made as a sweep makes them: the CSV holds each task's mean over
//! seeds and their average per axis value, the figure is drawn, and an axis no run carries is refused.

mod common;
use common::aeirl;

#[test]
fn the_scaled_score_against_a_grid_axis() {
    let dir = tempfile::tempdir().unwrap();
    let runs = dir.path().join("runs");
    let write_run = |episodes: u32, seed: u32, ret: f64| {
        let (e, s) = (episodes.to_string(), seed.to_string());
        let axes = [
            ("algo", "aeirl"),
            ("env", "hopper"),
            ("noise", "clean"),
            ("imitation.episodes", e.as_str()),
            ("seed", s.as_str()),
        ];
        let d = runs.join(format!("aeirl-hopper-episodes={episodes}-s{seed}"));
        common::finished_run(&d, &axes, &format!("0,10,0,0\n1000,{ret},0,1\n"), None);
    };
    for (episodes, seed, ret) in [
        (1, 0, 1000.0),
        (1, 1, 2000.0),
        (4, 0, 3000.0),
        (4, 1, 3400.0),
    ] {
        write_run(episodes, seed, ret);
    }
    let refs = "task,random,expert,expert_dataset\nhopper,0,4000,4000\n";
    std::fs::write(dir.path().join("refs.csv"), refs).unwrap();
    let report = |axis: &str| {
        aeirl(
            &[
                "report",
                "runs",
                "--references",
                "refs.csv",
                "--versus",
                axis,
                "--out",
                "out",
            ],
            dir.path(),
        )
    };
    let o = report("imitation.episodes");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.path().join("out");
    let csv = std::fs::read_to_string(out.join("versus-imitation.episodes.csv")).unwrap();
    // (1000 + 2000) / 2 / 4000 and (3000 + 3400) / 2 / 4000, per task and over tasks.
    for line in [
        "clean,aeirl,hopper,1,2,0.375,",
        "clean,aeirl,hopper,4,2,0.8,",
        "clean,aeirl,all,1,1,0.375,",
        "clean,aeirl,all,4,1,0.8,",
    ] {
        assert!(csv.contains(line), "{line} in\n{csv}");
    }
    assert!(out.join("versus-imitation.episodes.png").is_file());
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(
        readme.contains("## Against `imitation.episodes`")
            && readme.contains("| clean | aeirl | hopper | 0.375 | 0.800 |"),
        "{readme}"
    );
    let o = report("optimizer.gamma");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--versus optimizer.gamma") && err.contains("grid axis"),
        "{err}"
    );
}

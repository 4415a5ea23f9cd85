//! The scenario parser and validator (`quadsim::scenario::parse`) on arbitrary bytes as text.
//! Never panics; an error is one line naming the file; a scenario it accepts answers the cheap
//! accessors (its plan, reference, the SIMD flight, the `info` struct of its MAT-file, written
//! and read back) without panicking. `Scenario::simulate` is not called: too slow for a fuzzer.

#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use quadsim::report::mat::MatFile;
use quadsim::scenario;
use quadsim::trajectory::Trajectory;
use quadsim_fuzz::read_mat;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let path = Path::new("fuzz.toml");
    let s = match scenario::parse(&text, path) {
        Ok(s) => s,
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("fuzz.toml") && !msg.contains('\n'),
                "not one line naming the file: {msg:?}"
            );
            return;
        }
    };
    let _ = s.kind();
    let plan = &s.plan;
    let _ = (
        plan.model(),
        plan.model3d(),
        plan.controller_name(),
        plan.controller_label(),
        plan.closed_loop(),
        plan.duration(),
    );
    let reference = plan.reference();
    let _ = reference.duration();
    let boundaries = reference.boundaries();
    for (segment, t) in boundaries.iter().enumerate().take(1000) {
        let _ = reference.target(segment, *t);
    }
    let _ = s.flight_3d();
    // The MAT-file's info struct (from an empty trajectory of the scenario's method),
    // written and read back: a name of any Unicode round-trips.
    let traj = Trajectory::new("euler", Vec::new(), Vec::new());
    let description = scenario::run::description(&s);
    let mut m = MatFile::new(&description);
    m.push(
        "info",
        scenario::run::info(&s, &traj, &description, scenario::run::controller(&s)),
    );
    let bytes = m
        .to_bytes()
        .expect("a scenario's info struct is valid MAT content");
    let (_, vars) = read_mat(&bytes).unwrap_or_else(|e| panic!("{e}"));
    match &vars[0].1 {
        quadsim::report::mat::MatValue::Struct(fields) => {
            assert_eq!(
                fields[0],
                (
                    "name".to_string(),
                    quadsim::report::mat::MatValue::text(&s.name)
                )
            );
        }
        v => panic!("info read back as {v:?}"),
    }
});

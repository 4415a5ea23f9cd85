//! `quadsim grade` (`quadsim::grade::grade_bytes`) on arbitrary bytes, seeded with the lab's own
//! MAT-files (.ci/run): whatever a student submits, the grader gives a verdict — never a panic,
//! a hang or an allocation beyond its limits — and the verdict is consistent: unreadable input
//! has a reason, a pass has no failed check, a fail has at least one.

#![no_main]

use libfuzzer_sys::fuzz_target;
use quadsim::grade::{grade_bytes, Status};

fuzz_target!(|data: &[u8]| {
    let v = grade_bytes("fuzz.mat", data);
    let failed = v.checks.iter().filter(|c| !c.pass).count();
    match v.status {
        Status::Pass => assert_eq!(failed, 0, "{}", v.to_text()),
        Status::Fail => assert!(failed > 0, "{}", v.to_text()),
        Status::Unreadable => assert!(!v.to_text().is_empty()),
    }
    let _ = v.csv_row();
});

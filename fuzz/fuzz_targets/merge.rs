//! `quadsim sweep merge` (`quadsim_cli::sweep::merge`) on arbitrary shard files: the input is
//! split at 0xFF bytes into up to four files. Never panics; an error is one line; a refused merge
//! writes no output; nothing but the shards and the output is ever left in the folder.

#![no_main]

use std::fs;
use std::path::PathBuf;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("quadsim-fuzz-merge-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("a scratch folder");
    let mut inputs: Vec<PathBuf> = Vec::new();
    for (i, part) in data.splitn(4, |b| *b == 0xff).enumerate() {
        let p = dir.join(format!("s{i}.csv"));
        fs::write(&p, part).expect("a shard file");
        inputs.push(p);
    }
    let out = dir.join("merged.csv");
    match quadsim_cli::sweep::merge(&out, &inputs) {
        Ok(rows) => {
            let text = fs::read_to_string(&out).expect("a merged summary is text");
            let data_lines = text.lines().filter(|l| !l.starts_with('#')).count();
            assert_eq!(data_lines, rows + 1, "the header and one line per sample");
        }
        Err(e) => {
            let msg = format!("{e:#}");
            assert!(!msg.contains('\n'), "not one line: {msg:?}");
            assert!(!out.exists(), "a refused merge wrote {}", out.display());
        }
    }
    for e in fs::read_dir(&dir).expect("the folder").flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(
            name == "merged.csv" || (name.starts_with('s') && name.ends_with(".csv")),
            "left behind: {name}"
        );
    }
    let _ = fs::remove_dir_all(&dir);
});

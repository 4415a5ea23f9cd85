//! Summaries carry their provenance and `quadsim sweep merge` checks it (issue 10, item 3):
//! every summary starts with a provenance line (scenario hash, seed, sample count, shard) and
//! ends with a trailer (row count, checksum); merge refuses, in one line naming the file, any
//! set of shards that would not give the unsharded summary byte for byte, and writes nothing
//! then.

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use common::{quadsim, TempDir};

const SCENARIO: &str = r#"# a 1D sweep for the merge tests
[model]
kind = "1d"

[vehicle]
mass = 0.03

[solver]
method = "rk4"
dt = 0.01

[controller]
kind = "altitude"

[mission]
waypoints = [{ position = [0.0, 0.0, 1.0], hold = 1.0 }]

[sweep]
samples = 50
seed = 11

[[sweep.vary]]
key = "vehicle.mass"
uniform = [0.025, 0.035]
"#;

/// The shards of one sweep and the unsharded summary, made once per test.
struct Setup {
    tmp: TempDir,
    scenario: PathBuf,
    full: PathBuf,
    shards: Vec<PathBuf>,
}

fn sweep(scenario: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "sweep",
        scenario.to_str().unwrap(),
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = quadsim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn setup(tag: &str) -> Setup {
    let tmp = TempDir::new(tag);
    let scenario = tmp.0.join("m.toml");
    fs::write(&scenario, SCENARIO).unwrap();
    let full = tmp.0.join("full");
    sweep(&scenario, &full, &[]);
    let parts = tmp.0.join("parts");
    let mut shards = Vec::new();
    for k in 1..=4 {
        sweep(&scenario, &parts, &["--shard", &format!("{k}/4")]);
        shards.push(parts.join(format!("m_summary.shard{k}of4.csv")));
    }
    Setup {
        full: full.join("m_summary.csv"),
        tmp,
        scenario,
        shards,
    }
}

fn merge(out: &Path, inputs: &[&Path]) -> Output {
    let mut args = vec!["sweep", "merge", out.to_str().unwrap()];
    args.extend(inputs.iter().map(|p| p.to_str().unwrap()));
    quadsim(&args)
}

/// Merge refuses: exit 1, one line on stderr naming `names` and containing `needle`; the
/// output is not written and no temporary file is left beside it.
fn refused(out: &Path, inputs: &[&Path], names: &Path, needle: &str) {
    let o = merge(out, inputs);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{needle}: {e}");
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    assert!(
        e.contains(names.to_str().unwrap()),
        "names {}: {e}",
        names.display()
    );
    assert!(e.contains(needle), "{needle}: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.exists(), "{needle}: {} was written", out.display());
    let dir = out.parent().unwrap();
    let tmp: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(tmp.is_empty(), "temporary files left: {tmp:?}");
}

#[test]
fn summaries_carry_provenance_and_a_trailer() {
    let s = setup("merge-prov");
    let text = fs::read_to_string(&s.full).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let first = lines[0];
    assert!(
        first.starts_with("# quadsim sweep v1: scenario=fnv1a64:")
            && first.ends_with(" seed=11 samples=50 shard=1/1"),
        "{first}"
    );
    // The scenario's identity is the FNV-1a 64 of its bytes (16 hex digits).
    let hash = first
        .split("scenario=fnv1a64:")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in SCENARIO.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    assert_eq!(hash, format!("{h:016x}"));
    assert!(lines[1].starts_with("sample,vehicle.mass,final_error [m]"));
    // The trailer: the rows and the FNV-1a 64 of every byte above it.
    let last = *lines.last().unwrap();
    let body = &text[..text.len() - last.len() - 1];
    let mut c: u64 = 0xcbf2_9ce4_8422_2325;
    for b in body.bytes() {
        c = (c ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    assert_eq!(last, format!("# end: rows=50 checksum=fnv1a64:{c:016x}"));
    assert_eq!(lines.len(), 53);
    // A shard says which it is; its rows are its slice.
    let shard = fs::read_to_string(&s.shards[2]).unwrap();
    let l: Vec<&str> = shard.lines().collect();
    assert!(l[0].ends_with(" seed=11 samples=50 shard=3/4"), "{}", l[0]);
    assert!(l[0].contains(hash));
    assert!(l[2].starts_with("25,") && l[l.len() - 2].starts_with("36,"));
    assert!(l[l.len() - 1].starts_with("# end: rows=12 checksum=fnv1a64:"));
    // The good merge is still the unsharded summary, byte for byte.
    let merged = s.tmp.0.join("merged.csv");
    let inputs: Vec<&Path> = s.shards.iter().rev().map(PathBuf::as_path).collect();
    let o = merge(&merged, &inputs);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(fs::read(&merged).unwrap(), text.as_bytes());
    // And so is the merge of the unsharded summary alone.
    let again = s.tmp.0.join("again.csv");
    let o = merge(&again, &[&s.full]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(fs::read(&again).unwrap(), text.as_bytes());
}

#[test]
fn merge_refuses_shards_that_do_not_belong_together() {
    let s = setup("merge-mix");
    let out = s.tmp.0.join("merged.csv");
    let sh: Vec<&Path> = s.shards.iter().map(PathBuf::as_path).collect();
    // A missing shard (the last, and one in the middle).
    refused(&out, &sh[..3], sh[0], "shard 4 of 4 is missing");
    refused(
        &out,
        &[sh[0], sh[1], sh[3]],
        sh[0],
        "shard 3 of 4 is missing",
    );
    // A repeated shard: the same file twice, or a copy of it.
    refused(&out, &[sh[0], sh[1], sh[1], sh[2], sh[3]], sh[1], "twice");
    let copy = s.tmp.0.join("copy.csv");
    fs::copy(sh[1], &copy).unwrap();
    refused(
        &out,
        &[sh[0], sh[1], &copy, sh[2], sh[3]],
        &copy,
        "shard 2/4",
    );
    // A shard of another seed, another sample count, another scenario, another shard count.
    let other = s.tmp.0.join("other");
    sweep(&s.scenario, &other, &["--shard", "2/4", "--seed", "12"]);
    let seed = other.join("seed.csv");
    fs::rename(other.join("m_summary.shard2of4.csv"), &seed).unwrap();
    refused(&out, &[sh[0], &seed, sh[2], sh[3]], &seed, "seed 12");
    sweep(&s.scenario, &other, &["--shard", "2/4", "--samples", "60"]);
    let samples = other.join("samples.csv");
    fs::rename(other.join("m_summary.shard2of4.csv"), &samples).unwrap();
    refused(
        &out,
        &[sh[0], &samples, sh[2], sh[3]],
        &samples,
        "60 samples",
    );
    let edited = s.tmp.0.join("m.toml");
    fs::write(&edited, SCENARIO.replace("# a 1D sweep", "# a 1-D sweep")).unwrap();
    sweep(&edited, &other, &["--shard", "2/4"]);
    let scen = other.join("scenario.csv");
    fs::rename(other.join("m_summary.shard2of4.csv"), &scen).unwrap();
    refused(&out, &[sh[0], &scen, sh[2], sh[3]], &scen, "scenario");
    fs::write(&edited, SCENARIO).unwrap();
    sweep(&edited, &other, &["--shard", "2/5"]);
    let count = other.join("m_summary.shard2of5.csv");
    refused(&out, &[sh[0], &count, sh[2], sh[3]], &count, "shard 2/5");
    // The output is one of the inputs (by another path too): refused, the input untouched.
    let before = fs::read(sh[3]).unwrap();
    refused_in_place(sh[3], &sh, "is also one of the shards");
    let dotted = s.shards[3]
        .parent()
        .unwrap()
        .join(".")
        .join(s.shards[3].file_name().unwrap());
    refused_in_place(&dotted, &sh, "is also one of the shards");
    assert_eq!(fs::read(sh[3]).unwrap(), before);
}

/// Merge into an input: refused (exit 1, one line naming it) and the file kept as it was.
fn refused_in_place(out: &Path, inputs: &[&Path], needle: &str) {
    let o = merge(out, inputs);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains(out.to_str().unwrap()) && e.contains(needle),
        "{e}"
    );
}

#[test]
fn merge_refuses_damaged_shards() {
    let s = setup("merge-damage");
    let out = s.tmp.0.join("merged.csv");
    let good = fs::read_to_string(&s.shards[2]).unwrap();
    let bad = s.tmp.0.join("bad.csv");
    let with = |text: &str| -> Vec<PathBuf> {
        fs::write(&bad, text).unwrap();
        vec![
            s.shards[0].clone(),
            s.shards[1].clone(),
            bad.clone(),
            s.shards[3].clone(),
        ]
    };
    let check = |text: &str, needle: &str| {
        let inputs = with(text);
        let inputs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
        refused(&out, &inputs, &bad, needle);
    };
    let lines: Vec<&str> = good.lines().collect();
    let n = lines.len();
    // Cut off mid-row, after a whole row, or without its trailer.
    let cut = good.find(&format!("\n{}", &lines[5][..3])).unwrap() + 8;
    check(&good[..cut], "cut off");
    let cut = good.find(lines[5]).unwrap();
    check(&good[..cut], "cut off");
    check(&(lines[..n - 1].join("\n") + "\n"), "cut off");
    // Something after the trailer.
    check(&format!("{good}{}\n", lines[3]), "after its trailer");
    // An edited value (the checksum catches it) and an edited row count.
    let field = |line: &str, j: usize, to: &str| -> String {
        let mut f: Vec<&str> = line.split(',').collect();
        f[j] = to;
        f.join(",")
    };
    let v = lines[4].split(',').nth(2).unwrap();
    let edited = field(lines[4], 2, if v == "0.25" { "0.5" } else { "0.25" });
    check(&good.replacen(lines[4], &edited, 1), "checksum");
    let trailer = lines[n - 1].replace("rows=12", "rows=11");
    check(&good.replacen(lines[n - 1], &trailer, 1), "12 rows");
    // An extra or a missing column (in the header, in one row).
    check(
        &good.replacen(lines[1], &format!("{},extra", lines[1]), 1),
        "columns",
    );
    check(
        &good.replacen(lines[4], &format!("{},0", lines[4]), 1),
        "9 fields",
    );
    let short = &lines[4][..lines[4].rfind(',').unwrap()];
    check(&good.replacen(lines[4], short, 1), "7 fields");
    // Rows outside the shard's slice, repeated, or out of order.
    let outside = field(lines[2], 0, "40");
    check(&good.replacen(lines[2], &outside, 1), "sample 40");
    check(&good.replacen(lines[3], lines[2], 1), "sample 25");
    // Not a number where one should be.
    let word = field(lines[4], 2, "abc");
    check(&good.replacen(lines[4], &word, 1), "abc");
    // No provenance line, a damaged one, a partial summary, not a summary at all.
    check(&lines[1..].join("\n"), "provenance");
    check(&good.replacen("seed=11", "seed=x", 1), "provenance");
    check(
        &good.replacen("shard=3/4", "shard=3/4 partial=5", 1),
        "partial",
    );
    check(SCENARIO, "provenance");
    check("", "empty");
    fs::write(&bad, [0xff, 0xfe, b'\n', 0x80]).unwrap();
    let inputs = [
        s.shards[0].as_path(),
        s.shards[1].as_path(),
        bad.as_path(),
        s.shards[3].as_path(),
    ];
    refused(&out, &inputs, &bad, "UTF-8");
    // A folder, a file that does not exist.
    let missing = s.tmp.0.join("no-such.csv");
    refused(
        &out,
        &[s.shards[0].as_path(), &missing],
        &missing,
        "cannot read",
    );
    refused(&out, &[s.tmp.0.as_path()], &s.tmp.0, "cannot read");
    // A single empty file, alone.
    let empty = s.tmp.0.join("empty.csv");
    fs::write(&empty, "").unwrap();
    refused(&out, &[&empty], &empty, "empty");
}

/// The library's merge on arbitrary damage: every truncation and many byte edits of a shard
/// give an error (never a panic, never a merged file), and the intact shards merge.
#[test]
fn library_merge_never_panics_on_damaged_input() {
    let s = setup("merge-lib");
    let good = fs::read(&s.shards[1]).unwrap();
    let bad = s.tmp.0.join("bad.csv");
    let out = s.tmp.0.join("out.csv");
    let inputs = vec![
        s.shards[0].clone(),
        bad.clone(),
        s.shards[2].clone(),
        s.shards[3].clone(),
    ];
    for cut in 0..good.len() {
        fs::write(&bad, &good[..cut]).unwrap();
        assert!(
            quadsim_cli::sweep::merge(&out, &inputs).is_err(),
            "cut at {cut}"
        );
        assert!(!out.exists());
    }
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    for _ in 0..2000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let mut b = good.clone();
        let at = (x % b.len() as u64) as usize;
        let to = (x >> 32) as u8;
        if b[at] == to {
            continue;
        }
        b[at] = to;
        fs::write(&bad, &b).unwrap();
        assert!(
            quadsim_cli::sweep::merge(&out, &inputs).is_err(),
            "byte {at} set to {to}"
        );
        assert!(!out.exists());
    }
    fs::write(&bad, &good).unwrap();
    assert_eq!(quadsim_cli::sweep::merge(&out, &inputs).unwrap(), 50);
    assert_eq!(fs::read(&out).unwrap(), fs::read(&s.full).unwrap());
}

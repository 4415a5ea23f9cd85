//! The cluster path, for real: docs/sweeps.md's Slurm job array on a single-node Slurm.
//!
//! The test starts munged, slurmctld and slurmd (Debian's `munge` and `slurm-wlm`) as root on
//! localhost, with `tests/cluster/slurm.conf` filled in for a temporary folder, two free ports
//! and its own munge key. It takes the job script out of docs/sweeps.md (the `sh` block after
//! "Slurm job array:"), scales it down (the array, the shard count and the sample count; nothing
//! else is changed) and submits it with `sbatch`, `quadsim` on PATH, in a folder holding
//! `sweep.toml` (examples/sweep_mass_tilt_3d.toml). Once every task has finished (bounded
//! time), it runs the merge command the script's last line gives, then checks:
//!
//! - the merged summary is byte for byte the CSV of the unsharded sweep;
//! - every shard wrote its own CSV, MAT-file and figures (PNG, SVG) into the shared `results/`,
//!   each byte for byte what that shard writes when run alone into an empty folder, so no
//!   shard's file was overwritten by another's; and `results/` holds nothing else.
//!
//! Where Slurm cannot start (not installed, not root, a daemon that does not come up) the test
//! prints why and skips, except when the environment variable CI is set: then it fails.
//! Everything is torn down at the end, also when the test fails: the job is cancelled, the
//! daemons it started are stopped (by their process ids) and the temporary folder is removed.

use std::fs;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Tasks of the scaled-down job array (docs/sweeps.md: 32).
const SHARDS: usize = 3;
/// Samples of the scaled-down sweep (docs/sweeps.md: 1000000); not a multiple of SHARDS, so
/// the slices differ in size.
const SAMPLES: usize = 20;
/// How long the daemons get to come up, and the job array to finish.
const START_TIMEOUT: Duration = Duration::from_secs(60);
const JOB_TIMEOUT: Duration = Duration::from_secs(600);

fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty())
}

fn show(out: &Output) -> String {
    format!(
        "status: {}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// `name` on PATH or in the system binary folders (`/usr/sbin` is not on every PATH).
fn find_tool(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin", "/usr/bin", "/bin"].map(PathBuf::from))
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// The last `n` lines of a file, for failure messages.
fn tail(path: &Path, n: usize) -> String {
    let text = fs::read_to_string(path).unwrap_or_else(|e| format!("({e})"));
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// A free TCP port on 127.0.0.1.
fn free_port() -> std::io::Result<u16> {
    Ok(TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

/// The Slurm tools the test runs.
struct Tools {
    munged: PathBuf,
    slurmctld: PathBuf,
    slurmd: PathBuf,
    sbatch: PathBuf,
    squeue: PathBuf,
    sinfo: PathBuf,
    scontrol: PathBuf,
    scancel: PathBuf,
}

impl Tools {
    fn find() -> Result<Tools, String> {
        let get = |name: &str| {
            find_tool(name)
                .ok_or_else(|| format!("{name} is not installed (apt-get install slurm-wlm munge)"))
        };
        Ok(Tools {
            munged: get("munged")?,
            slurmctld: get("slurmctld")?,
            slurmd: get("slurmd")?,
            sbatch: get("sbatch")?,
            squeue: get("squeue")?,
            sinfo: get("sinfo")?,
            scontrol: get("scontrol")?,
            scancel: get("scancel")?,
        })
    }
}

/// A running single-node Slurm in a temporary folder; dropping it tears everything down.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    tools: Tools,
    /// The daemons this test started, by name, in start order.
    daemons: Vec<(&'static str, Child)>,
    /// The job submitted, to cancel if the test ends before it does.
    job: Option<String>,
}

impl Cluster {
    /// Starts munged, slurmctld and slurmd and waits for the node to be idle. `Err` says why
    /// Slurm cannot run here (whatever was started is torn down by the drop).
    fn start() -> Result<Cluster, String> {
        let tools = Tools::find()?;
        let uid = Command::new("id")
            .arg("-u")
            .output()
            .map_err(|e| format!("cannot run id -u: {e}"))?;
        if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
            return Err("the daemons need root, and this test does not run as root".into());
        }
        let host = fs::read_to_string("/proc/sys/kernel/hostname")
            .map_err(|e| format!("cannot read the host name: {e}"))?;
        let host = host
            .trim()
            .split('.')
            .next()
            .unwrap_or_default()
            .to_string();
        if host.is_empty() {
            return Err("this machine has no host name".into());
        }
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        // Short: munge's socket path must fit a sockaddr_un.
        let dir = PathBuf::from(format!("/tmp/qs-slurm-{}-{nanos}", std::process::id()));
        let conf = dir.join("slurm.conf");
        let mut cluster = Cluster {
            dir: dir.clone(),
            conf: conf.clone(),
            tools,
            daemons: Vec::new(),
            job: None,
        };
        let io = |what: &str, e: std::io::Error| format!("{what}: {e}");
        for sub in ["munge", "state", "spool", "log", "job"] {
            fs::create_dir_all(dir.join(sub)).map_err(|e| io("create the folders", e))?;
        }
        {
            use std::os::unix::fs::PermissionsExt;
            fs::set_permissions(dir.join("munge"), fs::Permissions::from_mode(0o700))
                .map_err(|e| io("chmod the munge folder", e))?;
            let mut key = vec![0u8; 1024];
            use std::io::Read;
            fs::File::open("/dev/urandom")
                .and_then(|mut f| f.read_exact(&mut key))
                .map_err(|e| io("read /dev/urandom", e))?;
            let key_path = dir.join("munge/munge.key");
            fs::write(&key_path, &key).map_err(|e| io("write the munge key", e))?;
            fs::set_permissions(&key_path, fs::Permissions::from_mode(0o400))
                .map_err(|e| io("chmod the munge key", e))?;
        }
        let template = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/cluster/slurm.conf");
        let ctld_port = free_port().map_err(|e| io("find a free port", e))?;
        let slurmd_port = loop {
            let p = free_port().map_err(|e| io("find a free port", e))?;
            if p != ctld_port {
                break p;
            }
        };
        let text = fs::read_to_string(&template)
            .map_err(|e| io(&format!("read {}", template.display()), e))?
            .replace("@DIR@", &dir.to_string_lossy())
            .replace("@HOST@", &host)
            .replace("@CTLD_PORT@", &ctld_port.to_string())
            .replace("@SLURMD_PORT@", &slurmd_port.to_string())
            .replace("@CPUS@", &(4 * SHARDS).to_string());
        assert!(
            !text.contains('@'),
            "a field of {} is not filled in",
            template.display()
        );
        fs::write(&conf, text).map_err(|e| io("write slurm.conf", e))?;

        let munge = dir.join("munge");
        cluster.spawn(
            "munged",
            Command::new(&cluster.tools.munged)
                .args(["--foreground", "--force"])
                .arg(format!("--key-file={}", munge.join("munge.key").display()))
                .arg(format!("--socket={}", munge.join("socket").display()))
                .arg(format!("--pid-file={}", munge.join("munged.pid").display()))
                .arg(format!(
                    "--log-file={}",
                    dir.join("log/munged.log").display()
                ))
                .arg(format!("--seed-file={}", munge.join("seed").display())),
        )?;
        cluster.wait_for("munged's socket", || munge.join("socket").exists())?;
        cluster.spawn(
            "slurmctld",
            Command::new(&cluster.tools.slurmctld)
                .args(["-D", "-i", "-f"])
                .arg(&conf),
        )?;
        cluster.spawn(
            "slurmd",
            Command::new(&cluster.tools.slurmd)
                .args(["-D", "-N", &host, "-f"])
                .arg(&conf),
        )?;
        let mut sinfo = cluster.cmd(&cluster.tools.sinfo);
        sinfo.args(["-h", "-N", "-o", "%T"]);
        cluster.wait_for("the node to be idle", || {
            let out = sinfo.output();
            out.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        })?;
        Ok(cluster)
    }

    /// A Slurm client command for this cluster.
    fn cmd(&self, tool: &Path) -> Command {
        let mut c = Command::new(tool);
        c.env("SLURM_CONF", &self.conf).stdin(Stdio::null());
        c
    }

    /// Starts a daemon in the foreground, its output in `log/NAME.out`.
    fn spawn(&mut self, name: &'static str, cmd: &mut Command) -> Result<(), String> {
        let out = fs::File::create(self.dir.join(format!("log/{name}.out")))
            .map_err(|e| format!("create {name}'s log: {e}"))?;
        let err = out.try_clone().map_err(|e| e.to_string())?;
        let child = cmd
            .env("SLURM_CONF", &self.conf)
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(|e| format!("cannot start {name}: {e}"))?;
        self.daemons.push((name, child));
        Ok(())
    }

    /// Polls `ready` until it holds, a daemon exits, or START_TIMEOUT passes.
    fn wait_for(&mut self, what: &str, mut ready: impl FnMut() -> bool) -> Result<(), String> {
        let t0 = Instant::now();
        loop {
            if ready() {
                return Ok(());
            }
            let exited = self
                .daemons
                .iter_mut()
                .find_map(|(name, child)| Some((*name, child.try_wait().ok()??)));
            if let Some((name, status)) = exited {
                return Err(format!(
                    "{name} exited ({status}) while waiting for {what}\n{}",
                    self.logs()
                ));
            }
            if t0.elapsed() > START_TIMEOUT {
                return Err(format!(
                    "waited {START_TIMEOUT:?} for {what}\n{}",
                    self.logs()
                ));
            }
            sleep(Duration::from_millis(200));
        }
    }

    /// The tails of the daemons' logs.
    fn logs(&self) -> String {
        let mut s = String::new();
        for f in [
            "munged.out",
            "munged.log",
            "slurmctld.out",
            "slurmctld.log",
            "slurmd.out",
            "slurmd.log",
        ] {
            let p = self.dir.join("log").join(f);
            if p.exists() {
                s.push_str(&format!("--- {f} ---\n{}\n", tail(&p, 15)));
            }
        }
        s
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if let Some(job) = self.job.take() {
            let _ = self
                .cmd(&self.tools.scancel)
                .arg(&job)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
            // Give slurmd a moment to end the job's steps before it stops itself.
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_secs(10) {
                let out = self
                    .cmd(&self.tools.squeue)
                    .args(["-h", "-j", &job])
                    .output();
                if !out.is_ok_and(|o| o.status.success() && !o.stdout.is_empty()) {
                    break;
                }
                sleep(Duration::from_millis(200));
            }
        }
        // Stop in reverse start order: slurmd, slurmctld, munged. SIGTERM, then SIGKILL.
        for (_, child) in self.daemons.iter_mut().rev() {
            let _ = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .stderr(Stdio::null())
                .status();
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_secs(10) {
                if !matches!(child.try_wait(), Ok(None)) {
                    break;
                }
                sleep(Duration::from_millis(100));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
        let _ = fs::remove_dir_all(&self.dir);
    }
}

/// docs/sweeps.md's Slurm job script, as written there.
fn docs_job_script() -> String {
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/sweeps.md");
    let text = fs::read_to_string(&doc).unwrap_or_else(|e| panic!("read {}: {e}", doc.display()));
    let after = text
        .split_once("Slurm job array:")
        .unwrap_or_else(|| panic!("{}: no \"Slurm job array:\"", doc.display()))
        .1;
    let block = after
        .split_once("```sh\n")
        .and_then(|(_, b)| b.split_once("```"))
        .unwrap_or_else(|| panic!("{}: no sh block after \"Slurm job array:\"", doc.display()))
        .0;
    block.to_string()
}

/// The script scaled down: the array, the shard count and the sample count; each must occur
/// exactly as docs/sweeps.md writes it today (a changed script fails here, so that the test
/// follows the docs rather than drifting from them).
fn scale_down(script: &str) -> String {
    let mut s = script.to_string();
    for (from, to) in [
        (
            "#SBATCH --array=1-32",
            format!("#SBATCH --array=1-{SHARDS}"),
        ),
        ("--samples 1000000", format!("--samples {SAMPLES}")),
        (
            "\"$SLURM_ARRAY_TASK_ID/32\"",
            format!("\"$SLURM_ARRAY_TASK_ID/{SHARDS}\""),
        ),
        ("shard*of32.csv", format!("shard*of{SHARDS}.csv")),
    ] {
        assert_eq!(
            s.matches(from).count(),
            1,
            "docs/sweeps.md's Slurm script no longer has `{from}` once; update tests/cluster.rs\n{script}"
        );
        s = s.replace(from, &to);
    }
    assert!(
        !s.contains("32"),
        "docs/sweeps.md's Slurm script has another 32 this test does not scale down\n{s}"
    );
    s
}

/// The merge command of the script's closing comment ("# afterwards, once:  quadsim sweep merge …").
fn merge_command(script: &str) -> String {
    script
        .lines()
        .find_map(|l| l.trim().strip_prefix("# afterwards, once:"))
        .map(|c| c.trim().to_string())
        .unwrap_or_else(|| panic!("the Slurm script has no '# afterwards, once:' line\n{script}"))
}

/// Runs `quadsim ARGS` in `dir`; panics with its output on failure.
fn quadsim(dir: &Path, args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("run quadsim");
    assert!(out.status.success(), "quadsim {args:?}\n{}", show(&out));
}

fn read(path: &Path) -> Vec<u8> {
    fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

/// The file names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("read {}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn docs_slurm_job_array_shards_and_merges_to_the_unsharded_sweep() {
    let t0 = Instant::now();
    let script = scale_down(&docs_job_script());
    let merge = merge_command(&script);
    let mut cluster = match Cluster::start() {
        Ok(c) => c,
        Err(why) => {
            assert!(
                !in_ci(),
                "CI is set, so the Slurm test must run, but Slurm cannot start here: {why}"
            );
            println!("skipping: Slurm cannot start here: {why}");
            return;
        }
    };
    println!("Slurm up in {:.1?}", t0.elapsed());

    // The job's folder: the script and sweep.toml, the file it names.
    let job_dir = cluster.dir.join("job");
    let example =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/sweep_mass_tilt_3d.toml");
    fs::copy(&example, job_dir.join("sweep.toml")).expect("copy the example to sweep.toml");
    fs::write(job_dir.join("job.sh"), &script).expect("write job.sh");
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_quadsim"))
        .parent()
        .unwrap()
        .to_path_buf();
    let path = std::env::join_paths(std::iter::once(bin_dir).chain(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    )))
    .unwrap();

    // Submit (sbatch passes its environment, PATH included, to the tasks) and wait.
    let out = cluster
        .cmd(&cluster.tools.sbatch)
        .arg("--parsable")
        .arg(format!("--chdir={}", job_dir.display()))
        .arg("job.sh")
        .env("PATH", &path)
        .current_dir(&job_dir)
        .output()
        .expect("run sbatch");
    assert!(out.status.success(), "sbatch\n{}", show(&out));
    let job = String::from_utf8_lossy(&out.stdout)
        .trim()
        .split(';')
        .next()
        .unwrap_or_default()
        .to_string();
    assert!(
        !job.is_empty() && job.bytes().all(|b| b.is_ascii_digit()),
        "sbatch printed no job id\n{}",
        show(&out)
    );
    cluster.job = Some(job.clone());
    let submitted = Instant::now();
    loop {
        let out = cluster
            .cmd(&cluster.tools.squeue)
            .args(["-h", "-j", &job, "-o", "%i %T"])
            .output()
            .expect("run squeue");
        if out.status.success() && out.stdout.is_empty() {
            break;
        }
        assert!(
            submitted.elapsed() < JOB_TIMEOUT,
            "job {job} still queued or running after {JOB_TIMEOUT:?}:\n{}\n{}",
            show(&out),
            cluster.logs()
        );
        sleep(Duration::from_millis(250));
    }
    let ran = submitted.elapsed();
    cluster.job = None;
    // Every task of the array completed with exit code 0.
    let out = cluster
        .cmd(&cluster.tools.scontrol)
        .args(["show", "job", &job])
        .output()
        .expect("run scontrol");
    let info = String::from_utf8_lossy(&out.stdout).into_owned();
    let task_log = |k: usize| job_dir.join(format!("slurm-{job}_{k}.out"));
    let task_logs: String = (1..=SHARDS)
        .map(|k| format!("--- task {k} ---\n{}\n", tail(&task_log(k), 20)))
        .collect();
    let states: Vec<&str> = info
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("JobState="))
        .collect();
    let codes: Vec<&str> = info
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("ExitCode="))
        .collect();
    assert!(
        states.len() == SHARDS
            && states.iter().all(|s| *s == "COMPLETED")
            && codes.iter().all(|c| *c == "0:0"),
        "the {SHARDS} tasks of job {job} did not all complete with exit code 0: states {states:?}, \
         exit codes {codes:?}\n{info}\n{task_logs}\n{}",
        cluster.logs()
    );

    // The merge, as the script's last line gives it (a shell expands the glob).
    let out = Command::new("bash")
        .args(["-c", &merge])
        .current_dir(&job_dir)
        .env("PATH", &path)
        .stdin(Stdio::null())
        .output()
        .expect("run bash");
    assert!(out.status.success(), "{merge}\n{}", show(&out));

    // References: the unsharded sweep, and each shard alone in an empty folder.
    let samples = SAMPLES.to_string();
    quadsim(
        &job_dir,
        &["sweep", "sweep.toml", "--samples", &samples, "--out", "ref"],
    );
    let results = job_dir.join("results");
    assert_eq!(
        read(&results.join("sweep_summary.csv")),
        read(&job_dir.join("ref/sweep_summary.csv")),
        "the merged summary is not the unsharded sweep's CSV byte for byte"
    );
    let mut expected = vec!["sweep_summary.csv".to_string()];
    for k in 1..=SHARDS {
        let alone = format!("alone{k}");
        let shard = format!("{k}/{SHARDS}");
        quadsim(
            &job_dir,
            &[
                "sweep",
                "sweep.toml",
                "--samples",
                &samples,
                "--shard",
                &shard,
                "--out",
                &alone,
            ],
        );
        let stem = format!("sweep_summary.shard{k}of{SHARDS}");
        let files = [
            format!("{stem}.csv"),
            format!("{stem}.mat"),
            format!("{stem}_metrics.png"),
            format!("{stem}_metrics.svg"),
        ];
        assert_eq!(
            names(&job_dir.join(&alone)),
            {
                let mut f = files.to_vec();
                f.sort();
                f
            },
            "shard {k} run alone wrote other files than this test expects"
        );
        for f in &files {
            let got = read(&results.join(f));
            assert!(!got.is_empty(), "{f} is empty");
            assert!(
                got == read(&job_dir.join(&alone).join(f)),
                "results/{f} is not what shard {k} writes alone: overwritten or mixed \
                 by another shard\n{task_logs}"
            );
        }
        expected.extend(files);
    }
    expected.sort();
    assert_eq!(
        names(&results),
        expected,
        "results/ should hold every shard's own files and the merged summary, nothing else"
    );
    println!(
        "Slurm job {job}: {SHARDS} tasks ran in {ran:.1?}; merge equals the unsharded sweep; \
         test took {:.1?}",
        t0.elapsed()
    );
    drop(cluster);
}

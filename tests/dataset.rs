//! `raylit dataset`: shards disjoint and complete (from `--shard` and from Slurm's and
//! Kubernetes' variables), failed items listed while the others are done, bad manifest
//! lines named before anything renders, a run killed with SIGKILL at random moments then
//! rerun ends complete (every file decodes, no temporary file left, nothing rendered twice),
//! and the hit layers against the sphere's equations.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, SystemTime};

fn raylit(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_raylit"));
    c.args(args);
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "JOB_COMPLETION_INDEX",
        "RAYLIT_SHARDS",
    ] {
        c.env_remove(v);
    }
    c.envs(env.iter().copied());
    c.output().expect("raylit runs")
}

fn model(name: &str) -> String {
    format!("{}/scenes/models/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// A small scene of a mesh and a sphere (geometry ids 0 and 1) in `dir`.
fn write_scene(dir: &Path, name: &str, mesh: &str) -> String {
    let text = format!(
        "[image]\nwidth = 40\nheight = 30\n[camera]\nposition = [0, 0.5, 5]\nlook_at = [0, 0, 0]\n\
         [[light]]\ntype = \"point\"\nposition = [2, 4, 5]\n\
         [[mesh]]\nfile = {:?}\nscale = 0.8\ntranslate = [-0.8, 0, 0]\n\
         [[sphere]]\ncenter = [1.1, 0, 0]\nradius = 0.7\n",
        model(mesh)
    );
    std::fs::write(dir.join(name), text).unwrap();
    name.to_string()
}

/// A manifest of `n` items in `dir`: scenes and bare meshes in turn, with every output on
/// some of them.
fn manifest(dir: &Path, n: usize) -> PathBuf {
    let meshes = ["suzanne.obj", "teapot.obj", "spot.obj", "colour-sphere.ply"];
    let mut lines = Vec::new();
    for i in 0..n {
        let mesh = meshes[i % meshes.len()];
        let outputs = if i % 3 == 0 {
            serde_json::json!([
                "color.png",
                "color.exr",
                "depth.exr",
                "normal.exr",
                "ids.exr",
                "npz"
            ])
        } else {
            serde_json::json!(["color.png"])
        };
        let line = if i % 2 == 0 {
            let scene = write_scene(dir, &format!("s{i}.toml"), mesh);
            serde_json::json!({"id": format!("item{i:02}"), "scene": scene, "outputs": outputs,
                               "views": [{"position": [0, 0.5, 5], "look_at": [0, 0, 0], "name": "a"},
                                         {"position": [3, 1, 4], "look_at": [0, 0, 0], "name": "b"}]})
        } else {
            serde_json::json!({"id": format!("item{i:02}"), "mesh": model(mesh), "outputs": outputs})
        };
        lines.push(line.to_string());
    }
    let path = dir.join("manifest.jsonl");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

/// Item folders holding a done.json.
fn done(out: &Path) -> BTreeSet<String> {
    let Ok(entries) = std::fs::read_dir(out) else {
        return BTreeSet::new();
    };
    entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("done.json").is_file())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

/// Every file under `dir`, relative.
fn tree(dir: &Path) -> Vec<PathBuf> {
    let mut all = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                all.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    all.sort();
    all
}

const SMALL: [&str; 6] = ["--width", "32", "--height", "24", "--views-per-item", "3"];

fn run_dataset(manifest: &Path, out: &Path, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut args = vec![
        "dataset",
        manifest.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ];
    args.extend_from_slice(&SMALL);
    args.extend_from_slice(extra);
    raylit(&args, env)
}

fn ids(n: usize, shard: usize, of: usize) -> BTreeSet<String> {
    (0..n)
        .filter(|i| i % of == shard)
        .map(|i| format!("item{i:02}"))
        .collect()
}

#[test]
fn shards_are_disjoint_and_complete() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), 7);
    let mut union = BTreeSet::new();
    for i in 0..3 {
        let out = dir.path().join(format!("out{i}"));
        let r = run_dataset(&m, &out, &["--shard", &format!("{i}/3")], &[]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let got = done(&out);
        assert_eq!(got, ids(7, i, 3), "shard {i}/3");
        assert!(union.is_disjoint(&got));
        union.extend(got);
    }
    assert_eq!(union, ids(7, 0, 1));
    // Three shards at once on one folder: every item once.
    let out = dir.path().join("shared");
    let children: Vec<_> = (0..3)
        .map(|i| {
            let mut c = Command::new(env!("CARGO_BIN_EXE_raylit"));
            c.args([
                "dataset",
                m.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(SMALL)
            .args(["--threads", "1", "--quiet", "--shard", &format!("{i}/3")]);
            c.spawn().unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    assert_eq!(done(&out), ids(7, 0, 1));
}

/// Environment variables of a run.
type Env<'a> = &'a [(&'a str, &'a str)];

#[test]
fn shards_come_from_slurm_and_kubernetes_variables() {
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(dir.path(), 5);
    let cases: [(Env, usize, usize); 4] = [
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
            1,
            3,
        ),
        // `--array=1-2`: task ids from 1.
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "2"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
            ],
            1,
            2,
        ),
        (
            &[("JOB_COMPLETION_INDEX", "0"), ("RAYLIT_SHARDS", "2")],
            0,
            2,
        ),
        (&[], 0, 1),
    ];
    for (k, (env, shard, of)) in cases.into_iter().enumerate() {
        let out = dir.path().join(format!("out{k}"));
        let r = run_dataset(&m, &out, &[], env);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success(), "{env:?}: {err}");
        assert_eq!(done(&out), ids(5, shard, of), "{env:?}");
        assert!(err.contains(&format!("shard {shard}/{of}")), "{err}");
    }
    // --shard wins over the environment.
    let out = dir.path().join("flag");
    let r = run_dataset(
        &m,
        &out,
        &["--shard", "2/3"],
        &[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ],
    );
    assert!(r.status.success());
    assert_eq!(done(&out), ids(5, 2, 3));
    let bad: [(Env, &str); 4] = [
        (&[("JOB_COMPLETION_INDEX", "1")], "RAYLIT_SHARDS"),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
            "SLURM_ARRAY_TASK_ID",
        ),
        (
            &[
                ("SLURM_ARRAY_TASK_ID", "x"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
            "SLURM_ARRAY_TASK_ID",
        ),
        (
            &[("JOB_COMPLETION_INDEX", "0"), ("RAYLIT_SHARDS", "0")],
            "JOB_COMPLETION_INDEX",
        ),
    ];
    for (env, says) in bad {
        let out = dir.path().join("bad");
        let r = run_dataset(&m, &out, &[], env);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{env:?}");
        assert!(err.contains(says), "{env:?}: {err}");
        assert!(!out.exists(), "{env:?}: nothing is written");
    }
    for flag in ["3/3", "1", "a/2", "0/0"] {
        let r = run_dataset(&m, &dir.path().join("bad"), &["--shard", flag], &[]);
        assert_eq!(r.status.code(), Some(1), "{flag}");
        assert!(String::from_utf8_lossy(&r.stderr).contains("--shard"));
    }
}

#[test]
fn failed_items_are_listed_and_the_others_done() {
    let dir = tempfile::tempdir().unwrap();
    let good = write_scene(dir.path(), "good.toml", "suzanne.obj");
    std::fs::write(dir.path().join("broken.toml"), "[camera\n").unwrap();
    std::fs::write(dir.path().join("empty.obj"), "").unwrap();
    let lines = [
        serde_json::json!({"id": "a", "scene": good}),
        serde_json::json!({"id": "missing", "mesh": "nowhere.obj"}),
        serde_json::json!({"id": "b", "mesh": model("suzanne.obj")}),
        serde_json::json!({"id": "broken", "scene": "broken.toml"}),
        serde_json::json!({"id": "empty", "mesh": "empty.obj"}),
        serde_json::json!({"id": "badview", "scene": good, "views": [{"position": [0, 0, 0], "look_at": [0, 0, 0]}]}),
    ];
    let m = dir.path().join("m.jsonl");
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(&m, text).unwrap();
    let out = dir.path().join("out");
    let r = run_dataset(&m, &out, &[], &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("4 of 6 items failed"), "{err}");
    assert_eq!(done(&out), ["a", "b"].map(String::from).into());
    let failed = std::fs::read_to_string(out.join("failed.jsonl")).unwrap();
    let rows: Vec<serde_json::Value> = failed
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let got: Vec<&str> = rows.iter().map(|r| r["id"].as_str().unwrap()).collect();
    assert_eq!(got, ["missing", "broken", "empty", "badview"]);
    for (row, says) in rows
        .iter()
        .zip(["nowhere.obj", "broken.toml", "empty.obj", "must differ"])
    {
        assert_eq!(row["shard"], "0/1");
        assert!(row["error"].as_str().unwrap().contains(says), "{row}");
    }
    // A failed item leaves no folder of files vouched for.
    assert!(!out.join("missing").join("done.json").exists());
    // Rerun: the done ones are skipped (untouched), the failing ones fail again.
    let stamp = |id: &str| {
        std::fs::metadata(out.join(id).join("done.json"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before = stamp("a");
    std::thread::sleep(Duration::from_millis(20));
    let r = run_dataset(&m, &out, &[], &[]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("2 skipped"));
    assert_eq!(stamp("a"), before);
    assert_eq!(
        std::fs::read_to_string(out.join("failed.jsonl"))
            .unwrap()
            .lines()
            .count(),
        8
    );
    // A timeout fails an item that renders too long.
    let slow = dir.path().join("slow.jsonl");
    std::fs::write(
        &slow,
        format!(
            "{}\n",
            serde_json::json!({"id": "slow", "mesh": model("stanford-bunny.obj")})
        ),
    )
    .unwrap();
    let r = raylit(
        &[
            "dataset",
            slow.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--timeout",
            "0.05",
            "--views-per-item",
            "200",
            "--threads",
            "1",
        ],
        &[],
    );
    assert_eq!(r.status.code(), Some(1));
    let failed = std::fs::read_to_string(out.join("failed.jsonl")).unwrap();
    let last: serde_json::Value = serde_json::from_str(failed.lines().last().unwrap()).unwrap();
    assert_eq!(last["id"], "slow");
    assert!(
        last["error"].as_str().unwrap().contains("timed out"),
        "{last}"
    );
}

#[test]
fn bad_manifest_lines_are_named_before_anything_renders() {
    let dir = tempfile::tempdir().unwrap();
    let good = serde_json::json!({"id": "ok", "mesh": model("suzanne.obj")}).to_string();
    let cases = [
        ("{\"id\": ", "expected one JSON object"),
        ("[1, 2]", "expected one JSON object"),
        (r#"{"mesh": "x.obj"}"#, "id: missing"),
        (r#"{"id": "a/b", "mesh": "x.obj"}"#, "id"),
        (r#"{"id": ".hidden", "mesh": "x.obj"}"#, "id"),
        (r#"{"id": "ok", "mesh": "x.obj"}"#, "also the id of line 1"),
        (r#"{"id": "z"}"#, "scene: missing"),
        (
            r#"{"id": "z", "mesh": "x.obj", "scene": "y.toml"}"#,
            "not both",
        ),
        (
            r#"{"id": "z", "mesh": "x.obj", "outputs": ["depth.png"]}"#,
            "outputs: unknown output",
        ),
        (
            r#"{"id": "z", "mesh": "x.obj", "outputs": ["npz", "npz"]}"#,
            "twice",
        ),
        (r#"{"id": "z", "mesh": "x.obj", "views": 3}"#, "views"),
        (
            r#"{"id": "z", "mesh": "x.obj", "colour": 3}"#,
            "colour: unknown key",
        ),
    ];
    for (line, says) in cases {
        let m = dir.path().join("m.jsonl");
        std::fs::write(&m, format!("{good}\n{line}\n{good}\n")).unwrap();
        let out = dir.path().join("out");
        let r = run_dataset(&m, &out, &[], &[]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{line}");
        assert!(
            err.contains(&format!("{}: line 2", m.display())),
            "{line}: {err}"
        );
        assert!(err.contains(says), "{line}: {err}");
        assert!(!out.exists(), "{line}: nothing is written");
    }
}

/// A minimal `.npz` reader (ZIP local headers, stored entries) checking each entry's CRC
/// with `crc32fast` and its `.npy` header: the names and shapes of the arrays.
fn npz_arrays(bytes: &[u8]) -> BTreeMap<String, String> {
    let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]) as usize;
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
    let mut arrays = BTreeMap::new();
    let mut at = 0;
    while u32_at(at) == 0x0403_4b50 {
        assert_eq!(u16_at(at + 8), 0, "stored");
        let (crc, size) = (u32_at(at + 14), u32_at(at + 18) as usize);
        let (name_len, extra) = (u16_at(at + 26), u16_at(at + 28));
        let name = std::str::from_utf8(&bytes[at + 30..at + 30 + name_len]).unwrap();
        let data = &bytes[at + 30 + name_len + extra..][..size];
        assert_eq!(crc32fast::hash(data), crc, "{name}");
        assert_eq!(&data[..8], b"\x93NUMPY\x01\x00");
        let header_len = u16::from_le_bytes([data[8], data[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&data[10..10 + header_len]).unwrap();
        arrays.insert(
            name.trim_end_matches(".npy").to_string(),
            header.trim().to_string(),
        );
        at += 30 + name_len + extra + size;
    }
    // The end record, then the central directory it points to: one entry per local
    // header, at its offset, with its name.
    let end = bytes.len() - 22;
    assert_eq!(u32_at(end), 0x0605_4b50, "the end of the central directory");
    let (count, start) = (u16_at(end + 10), u32_at(end + 16) as usize);
    assert_eq!((count, start), (arrays.len(), at));
    let mut entry = start;
    let mut local = 0;
    for _ in 0..count {
        assert_eq!(u32_at(entry), 0x0201_4b50, "a central directory entry");
        let (name_len, extra, comment) =
            (u16_at(entry + 28), u16_at(entry + 30), u16_at(entry + 32));
        assert_eq!(
            u32_at(entry + 42) as usize,
            local,
            "its local header's offset"
        );
        assert_eq!(
            bytes[entry + 46..entry + 46 + name_len],
            bytes[local + 30..local + 30 + name_len]
        );
        local += 30 + u16_at(local + 26) + u16_at(local + 28) + u32_at(local + 18) as usize;
        entry += 46 + name_len + extra + comment;
    }
    assert_eq!(entry, end);
    arrays
}

/// Every file of a finished item decodes.
fn check_item(dir: &Path) {
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("done.json")).unwrap()).unwrap();
    let views = record["views"].as_u64().unwrap() as usize;
    let mut names = BTreeSet::new();
    for f in tree(dir) {
        let path = dir.join(&f);
        let name = f.to_string_lossy().into_owned();
        assert!(
            !name.starts_with('.'),
            "a temporary file: {}",
            path.display()
        );
        if name == "done.json" {
            continue;
        }
        names.insert(name.split('.').next().unwrap().to_string());
        if name.ends_with(".png") {
            image::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        } else if name.ends_with(".exr") {
            exr::prelude::read_all_flat_layers_from_file(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        } else if name.ends_with(".npz") {
            let arrays = npz_arrays(&std::fs::read(&path).unwrap());
            assert_eq!(arrays.len(), 11, "{arrays:?}");
            assert!(arrays["color"].contains("'<f4'"), "{arrays:?}");
            assert!(arrays["geometry_id"].contains("'<i4'"), "{arrays:?}");
        } else {
            panic!("unexpected file {}", path.display());
        }
    }
    assert_eq!(names.len(), views, "{}: one name per view", dir.display());
}

/// A tiny deterministic generator (SplitMix64) for the kill times.
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[test]
fn runs_killed_at_random_moments_finish_on_a_rerun() {
    let dir = tempfile::tempdir().unwrap();
    let n = 8;
    let m = manifest(dir.path(), n);
    // Kill times are drawn within half of one whole run's wall time, measured here; a
    // seed whose first run still ends before its kill starts again, with kills sooner.
    let started = std::time::Instant::now();
    let r = run_dataset(&m, &dir.path().join("timing"), &["--quiet"], &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let whole = (started.elapsed().as_millis() as u64).max(20);
    for seed in 1..=5u64 {
        let out = dir.path().join(format!("out{seed}"));
        let mut state = seed;
        // done.json of each item as first seen: it must never change after.
        let mut seen: BTreeMap<String, (SystemTime, String)> = BTreeMap::new();
        let mut kills = 0;
        let mut scale = (whole / 2).max(2);
        let mut run = 0;
        while run < 6 {
            let mut child = Command::new(env!("CARGO_BIN_EXE_raylit"))
                .args([
                    "dataset",
                    m.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                ])
                .args(SMALL)
                .args(["--threads", "2", "--quiet"])
                .spawn()
                .unwrap();
            std::thread::sleep(Duration::from_millis(1 + next(&mut state) % scale));
            let killed = child.try_wait().unwrap().is_none();
            if killed {
                child.kill().unwrap(); // SIGKILL
                kills += 1;
            }
            child.wait().unwrap();
            if run == 0 && !killed && scale > 1 {
                std::fs::remove_dir_all(&out).unwrap();
                scale /= 2;
                continue;
            }
            run += 1;
            for id in done(&out) {
                let path = out.join(&id).join("done.json");
                let stamp = std::fs::metadata(&path).unwrap().modified().unwrap();
                let text = std::fs::read_to_string(&path).unwrap();
                let first = seen.entry(id.clone()).or_insert((stamp, text.clone()));
                assert_eq!(*first, (stamp, text), "seed {seed}: {id} rendered twice");
            }
        }
        assert!(kills > 0, "seed {seed}: no run was killed");
        let r = run_dataset(&m, &out, &["--quiet"], &[]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert_eq!(done(&out), ids(n, 0, 1), "seed {seed}");
        for (id, (stamp, text)) in &seen {
            let path = out.join(id).join("done.json");
            assert_eq!(
                std::fs::metadata(&path).unwrap().modified().unwrap(),
                *stamp,
                "{id}"
            );
            assert_eq!(&std::fs::read_to_string(&path).unwrap(), text, "{id}");
        }
        for id in done(&out) {
            check_item(&out.join(id));
        }
        let top: Vec<PathBuf> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| !p.is_dir())
            .collect();
        assert!(top.is_empty(), "seed {seed}: {top:?}");
    }
}

/// Depth, normal, position, distance and ids of the sphere (geometry 1, after the mesh)
/// against its equations: `|p - c| = r`, `n = (p - c) / r`, depth `(p - eye) . forward`.
#[test]
fn hit_layers_follow_the_spheres_equations() {
    let dir = tempfile::tempdir().unwrap();
    // A square left of the sphere, facing the camera (geometry 0).
    let square = "v -2 -0.9 0\nv 0 -0.9 0\nv 0 0.9 0\nv -2 0.9 0\nf 1 2 3\nf 1 3 4\n";
    std::fs::write(dir.path().join("square.obj"), square).unwrap();
    let text =
        "[image]\nwidth = 40\nheight = 30\n[camera]\nposition = [0, 0.5, 5]\nlook_at = [0, 0, 0]\n\
                [[light]]\ntype = \"point\"\nposition = [2, 4, 5]\n\
                [[mesh]]\nfile = \"square.obj\"\n\
                [[sphere]]\ncenter = [1.1, 0, 0]\nradius = 0.7\n";
    std::fs::write(dir.path().join("s.toml"), text).unwrap();
    let scene = "s.toml";
    let m = dir.path().join("m.jsonl");
    let line = serde_json::json!({"id": "s", "scene": scene,
        "outputs": ["depth.exr", "normal.exr", "ids.exr", "npz"]});
    std::fs::write(&m, format!("{line}\n")).unwrap();
    let out = dir.path().join("out");
    let r = run_dataset(&m, &out, &[], &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let read = |name: &str| {
        let image = exr::prelude::read_all_flat_layers_from_file(out.join("s").join(name)).unwrap();
        let layer = &image.layer_data[0];
        (layer.channel_data.list.iter())
            .map(|c| (c.name.to_string(), c.sample_data.clone()))
            .collect::<BTreeMap<_, _>>()
    };
    let f32s = |s: &exr::prelude::FlatSamples| s.values_as_f32().collect::<Vec<f32>>();
    let depth = read("0.depth.exr");
    let normal = read("0.normal.exr");
    let ids = read("0.ids.exr");
    let z = f32s(&depth["Z"]);
    let n: Vec<Vec<f32>> = ["N.X", "N.Y", "N.Z"]
        .iter()
        .map(|k| f32s(&normal[*k]))
        .collect();
    let exr::prelude::FlatSamples::U32(g) = &ids["geometry_id"] else {
        panic!("u32 ids")
    };
    let exr::prelude::FlatSamples::U32(p) = &ids["primitive_id"] else {
        panic!("u32 ids")
    };
    let eye = glam::DVec3::new(0.0, 0.5, 5.0);
    let forward = (-eye).normalize();
    let centre = glam::DVec3::new(1.1, 0.0, 0.0);
    let (mut sphere, mut mesh, mut miss) = (0, 0, 0);
    // The sphere's pixels from the ray through each pixel centre, in f64.
    let right = forward.cross(glam::DVec3::Y).normalize();
    let up = right.cross(forward);
    let half = (22.5f64).to_radians().tan();
    for y in 0..30 {
        for x in 0..40 {
            let i = y * 40 + x;
            let sx = ((x as f64 + 0.5) / 20.0 - 1.0) * half * 40.0 / 30.0;
            let sy = (1.0 - (y as f64 + 0.5) / 15.0) * half;
            let d = (forward + right * sx + up * sy).normalize();
            // |eye + t d - c| = r: the nearer root.
            let oc = eye - centre;
            let b = oc.dot(d);
            let disc = b * b - (oc.length_squared() - 0.49);
            match g[i] {
                1 => {
                    sphere += 1;
                    assert_eq!(p[i], 0);
                    assert!(disc > -1e-3, "({x}, {y}) is on the sphere");
                    let t = -b - disc.max(0.0).sqrt();
                    let hit = eye + d * t;
                    let want_z = (hit - eye).dot(forward);
                    assert!(
                        (f64::from(z[i]) - want_z).abs() < 1e-3,
                        "({x}, {y}): {} vs {want_z}",
                        z[i]
                    );
                    let want_n = (hit - centre) / 0.7;
                    for k in 0..3 {
                        assert!((f64::from(n[k][i]) - want_n[k]).abs() < 2e-3, "({x}, {y})");
                    }
                }
                0 => {
                    mesh += 1;
                    assert!(p[i] < 2, "one of the square's two triangles");
                    assert!(
                        (f64::from(n[2][i]) - 1.0).abs() < 1e-6,
                        "the square faces +z"
                    );
                }
                u32::MAX => {
                    miss += 1;
                    assert!(z[i].is_infinite() && n[0][i] == 0.0);
                    assert_eq!(p[i], u32::MAX);
                }
                other => panic!("geometry {other}"),
            }
        }
    }
    assert!(
        sphere > 50 && mesh > 50 && miss > 50,
        "{sphere} {mesh} {miss}"
    );
    let npz = npz_arrays(&std::fs::read(out.join("s").join("0.npz")).unwrap());
    assert!(npz["position"].contains("(30, 40, 3)"), "{npz:?}");
    assert!(npz["depth"].contains("(30, 40)"), "{npz:?}");
}

/// Geometry ids of two OBJ objects (two triangles each) and a sphere, seen head-on through
/// an orthographic camera: the triangle each chosen pixel centre lies in, found from the
/// squares' corners, is what `render --pixel` prints (`geometry_id`, `primitive_id`, and the
/// scene's primitive) and what `ids.exr` holds there.
#[test]
fn pixel_and_ids_exr_give_each_objects_ids() {
    let dir = tempfile::tempdir().unwrap();
    // Squares x in [-1.8, -0.2] (object "left") and [0.2, 1.8] ("right"), y in [-1, 1],
    // each cut along its diagonal from (x0, -1) to (x1, 1): below it the first triangle.
    let square = |x0: f64, first: usize| {
        let x1 = x0 + 1.6;
        format!(
            "v {x0} -1 0\nv {x1} -1 0\nv {x1} 1 0\nv {x0} 1 0\nf {a} {b} {c}\nf {a} {c} {d}\n",
            a = first,
            b = first + 1,
            c = first + 2,
            d = first + 3
        )
    };
    let obj = format!("o left\n{}o right\n{}", square(-1.8, 1), square(0.2, 5));
    std::fs::write(dir.path().join("two.obj"), obj).unwrap();
    // 40 x 40 pixels over [-2, 2]^2: pixel (i, j) is centred at (-2 + (i + 0.5) / 10,
    // 2 - (j + 0.5) / 10).
    let text = "[image]\nwidth = 40\nheight = 40\n\
        [camera]\ntype = \"orthographic\"\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\nheight = 4\n\
        [[light]]\ntype = \"point\"\nposition = [0, 0, 5]\n\
        [[mesh]]\nfile = \"two.obj\"\n\
        [[sphere]]\ncenter = [0, 1.6, 0]\nradius = 0.3\n";
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, text).unwrap();
    let centre = |i: u32, j: u32| {
        (
            -2.0 + (f64::from(i) + 0.5) / 10.0,
            2.0 - (f64::from(j) + 0.5) / 10.0,
        )
    };
    // (geometry, primitive within it, the scene's primitive) of the point (x, y).
    let expected = |(x, y): (f64, f64)| -> (u32, u32, u32) {
        if x.hypot(y - 1.6) < 0.3 {
            return (2, 0, 4);
        }
        let (g, x0) = if x < 0.0 { (0, -1.8) } else { (1, 0.2) };
        assert!(
            (x0..x0 + 1.6).contains(&x) && y.abs() < 1.0,
            "({x}, {y}) on a square"
        );
        let below = y < -1.0 + (x - x0) * 2.0 / 1.6;
        let k = if below { 0 } else { 1 };
        (g, k, 2 * g + k)
    };
    let pixels = [(8, 28), (4, 12), (30, 28), (34, 12), (20, 4)];
    let mut seen = BTreeSet::new();
    let ids_of = |stdout: &str, label: &str| -> u32 {
        let at = stdout
            .find(label)
            .unwrap_or_else(|| panic!("{label} in {stdout}"));
        let digits: String = stdout[at + label.len()..]
            .chars()
            .skip_while(|c| *c == ' ')
            .take_while(char::is_ascii_digit)
            .collect();
        digits.parse().unwrap()
    };
    for (i, j) in pixels {
        let want = expected(centre(i, j));
        seen.insert(want);
        let r = raylit(
            &[
                "render",
                scene.to_str().unwrap(),
                "-q",
                "--pixel",
                &format!("{i},{j}"),
            ],
            &[],
        );
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let stdout = String::from_utf8_lossy(&r.stdout);
        let got = (
            ids_of(&stdout, "geometry_id"),
            ids_of(&stdout, "primitive_id"),
            ids_of(&stdout, "hit primitive"),
        );
        assert_eq!(got, want, "pixel ({i}, {j}):\n{stdout}");
    }
    assert_eq!(
        seen.len(),
        pixels.len(),
        "every triangle and the sphere once"
    );
    let m = dir.path().join("m.jsonl");
    let line = serde_json::json!({"id": "s", "scene": "s.toml", "outputs": ["ids.exr"]});
    std::fs::write(&m, format!("{line}\n")).unwrap();
    let out = dir.path().join("out");
    let r = run_dataset(&m, &out, &[], &[]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let image =
        exr::prelude::read_all_flat_layers_from_file(out.join("s").join("0.ids.exr")).unwrap();
    let channel = |name: &str| -> Vec<u32> {
        let c = (image.layer_data[0].channel_data.list.iter())
            .find(|c| c.name == *name)
            .unwrap();
        let exr::prelude::FlatSamples::U32(v) = &c.sample_data else {
            panic!("u32 ids")
        };
        v.clone()
    };
    let (g, p) = (channel("geometry_id"), channel("primitive_id"));
    for (i, j) in pixels {
        let (geometry, primitive, _) = expected(centre(i, j));
        let at = (j * 40 + i) as usize;
        assert_eq!(
            (g[at], p[at]),
            (geometry, primitive),
            "ids.exr at ({i}, {j})"
        );
    }
}

//! The `gridrt render` exporter end to end: shards, the pipelined path, streamed statistics,
//! failures, `info --json`, and the render-farm recipes in deploy/.

use std::collections::BTreeMap;
mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::ScratchDir;

fn gridrt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gridrt"))
}

fn temp_dir(name: &str) -> ScratchDir {
    ScratchDir::new(&format!("export-{name}"))
}

fn run(args: &[&str]) -> Output {
    let output = gridrt().args(args).output().unwrap();
    eprintln!("{}", String::from_utf8_lossy(&output.stderr));
    output
}

/// Every file under `dir` by name, with its bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&path).unwrap())
        })
        .collect()
}

fn out_pattern(dir: &Path, file: &str) -> String {
    dir.join(file).to_str().unwrap().to_string()
}

const FRAMES: &str = "0..7";
const SIZE: &str = "40x24";

#[test]
fn three_shards_together_write_the_unsharded_run_byte_for_byte() {
    let whole = temp_dir("whole");
    let shards = temp_dir("shards");
    let out = out_pattern(&whole, "f_####.png");
    let output = run(&[
        "render", "--frames", FRAMES, "--size", SIZE, "--quiet", "--out", &out,
    ]);
    assert!(output.status.success());
    for shard in ["0/3", "1/3", "2/3"] {
        let shard_dir = temp_dir(&format!("shard{}", &shard[..1]));
        let out = out_pattern(&shard_dir, "f_####.png");
        let output = run(&[
            "render", "--frames", FRAMES, "--size", SIZE, "--quiet", "--out", &out, "--shard",
            shard,
        ]);
        assert!(output.status.success(), "shard {shard}");
        let index: usize = shard[..1].parse().unwrap();
        for (name, bytes) in files(&shard_dir) {
            let frame: usize = name[2..6].parse().unwrap();
            assert_eq!(frame % 3, index, "shard {shard} wrote {name}");
            assert!(!shards.join(&name).exists(), "{name} written by two shards");
            std::fs::write(shards.join(&name), bytes).unwrap();
        }
    }
    let (whole, shards) = (files(&whole), files(&shards));
    assert_eq!(whole.len(), 7);
    assert_eq!(
        whole.keys().collect::<Vec<_>>(),
        shards.keys().collect::<Vec<_>>()
    );
    for (name, bytes) in &whole {
        assert!(bytes == &shards[name], "{name} differs between the runs");
    }
}

#[test]
fn pipelined_and_one_at_a_time_runs_write_the_same_bytes() {
    let pipelined = temp_dir("pipelined");
    let serial = temp_dir("serial");
    for (dir, extra) in [(&pipelined, None), (&serial, Some("--no-pipeline"))] {
        let out = out_pattern(dir, "f_####.exr");
        let mut args = vec![
            "render", "--frames", "1..5", "--size", SIZE, "--quiet", "--aov", "--out", &out,
        ];
        args.extend(extra);
        assert!(run(&args).status.success(), "{extra:?}");
    }
    let (a, b) = (files(&pipelined), files(&serial));
    assert_eq!(a.len(), 8, "4 images and 4 AOV files");
    assert_eq!(a, b);
}

#[test]
fn stats_stream_one_json_object_per_frame() {
    let dir = temp_dir("stats");
    let stats = dir.join("nested/stats.jsonl");
    let out = out_pattern(&dir, "f_####.png");
    let output = run(&[
        "render",
        "--frames",
        "2..=4",
        "--size",
        SIZE,
        "--quiet",
        "--out",
        &out,
        "--tile-size",
        "16",
        "--stats",
        stats.to_str().unwrap(),
    ]);
    assert!(output.status.success());
    let text = std::fs::read_to_string(&stats).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|line| serde_json::from_str(line).unwrap())
        .collect();
    let mut frames: Vec<u64> = lines.iter().map(|l| l["frame"].as_u64().unwrap()).collect();
    frames.sort();
    assert_eq!(frames, [2, 3, 4]);
    for line in &lines {
        assert!(!line["adapter"].as_str().unwrap().is_empty());
        assert_eq!(line["options"]["size"], serde_json::json!([40, 24]));
        assert_eq!(line["options"]["tile_size"], 16);
        assert!(!line["stats"]["pass_ms"].as_array().unwrap().is_empty());
        assert!(line["stats"]["triangles"].as_u64().unwrap() > 0);
        assert!(line["stats"]["triangles_tested"].as_u64().unwrap() > 0);
    }
}

#[test]
fn a_failed_frame_stops_the_run_with_the_frames_before_it_on_disk() {
    let dir = temp_dir("fail");
    // A directory where frame 3's image should go makes its write fail.
    std::fs::create_dir_all(dir.join("f_0003.png")).unwrap();
    let stats = dir.join("stats.jsonl");
    let out = out_pattern(&dir, "f_####.png");
    let args = [
        "render",
        "--frames",
        "0..8",
        "--size",
        "16x16",
        "--quiet",
        "--out",
        &out,
        "--stats",
        stats.to_str().unwrap(),
    ];
    let output = run(&args);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("frame 3: cannot write"), "{stderr}");
    for frame in 0..3 {
        assert!(
            dir.join(format!("f_{frame:04}.png")).is_file(),
            "frame {frame}"
        );
    }
    let streamed = std::fs::read_to_string(&stats).unwrap();
    for frame in 0..3 {
        assert!(
            streamed.contains(&format!("\"frame\":{frame},")),
            "stats of frame {frame} were streamed before the failure"
        );
    }

    let mut keep_going = args.to_vec();
    keep_going.push("--keep-going");
    let output = run(&keep_going);
    assert!(!output.status.success(), "failures still fail the run");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("1 of 8 frames failed (7 written)"),
        "{stderr}"
    );
    assert!(stderr.contains("frame 3: cannot write"), "{stderr}");
    for frame in (0..8).filter(|&f| f != 3) {
        assert!(
            dir.join(format!("f_{frame:04}.png")).is_file(),
            "frame {frame}"
        );
    }
}

#[test]
fn info_json_describes_the_adapter_and_a_scene() {
    let output = run(&["info", "--json"]);
    assert!(output.status.success());
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(!json["adapter"]["name"].as_str().unwrap().is_empty());
    assert!(
        json["limits"]["max_storage_buffer_binding_size"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert!(json["timestamp_queries"].is_boolean());
    // The primitives' shapes for this adapter class, as the library picks them.
    let gpu = gridrt::Gpu::new().unwrap();
    let config = gridrt::internals::primitives::PrimitiveConfig::for_gpu(&gpu);
    assert_eq!(json["subgroups"], gpu.supports_subgroups());
    assert_eq!(
        json["primitives"]["scan_kernels"],
        config.scan_kernels.name()
    );
    assert_eq!(json["primitives"]["sort_items"], config.sort_items);
    assert_eq!(json["primitives"]["chunk_items"], config.chunk_items);
    assert_eq!(
        json["camera_grid_defaults"]["slice_spacing"],
        gridrt::render::DEFAULT_SLICE_SPACING.name()
    );
    assert_eq!(
        json["camera_grid_defaults"]["near_clip"].as_f64(),
        Some(f64::from(gridrt::render::DEFAULT_NEAR_CLIP))
    );

    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/obj/shapes.obj");
    let output = run(&["info", "--json", scene]);
    assert!(output.status.success());
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(json["scene"]["triangles"].as_u64().unwrap() > 0);
    assert!(json["warnings"].is_array());
}

#[test]
fn bad_shards_get_clear_messages() {
    for (shard, expected) in [
        ("3/3", "below N"),
        ("0/0", "at least 1"),
        ("1", "I/N"),
        ("a/2", "whole numbers"),
    ] {
        let output = run(&["render", "--shard", shard, "--dry-run"]);
        assert!(!output.status.success(), "{shard}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains(expected), "{shard}: {stderr}");
    }
}

/// `script` with `$NAME` and `${NAME}` replaced from `vars`, split into words (the recipes
/// quote nothing, so whitespace splitting is the shell's).
fn expand_words(script: &str, vars: &[(&str, &str)]) -> Vec<String> {
    let mut text = script.to_string();
    for (name, value) in vars {
        text = text
            .replace(&format!("${{{name}}}"), value)
            .replace(&format!("${name}"), value);
    }
    assert!(!text.contains('$'), "unexpanded variable in {text:?}");
    text.split_whitespace().map(str::to_string).collect()
}

/// Runs a recipe's `gridrt ...` words (without `gridrt`) as a dry run from the repository
/// root and returns the frames it would render.
fn dry_run_frames(words: &[String]) -> Vec<usize> {
    assert_eq!(words[0], "gridrt");
    let output = gridrt()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(&words[1..])
        .arg("--dry-run")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{words:?} rejected: {stderr}");
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|line| {
            let number = line.strip_prefix("frame ").unwrap().split(':').next();
            number.unwrap().parse().unwrap()
        })
        .collect()
}

/// The frames of the example scene the repository's recipes render by default.
const EXAMPLE_SCENE: &str = "assets/scenes/example.toml";

fn example_frame_count() -> usize {
    gridrt::scene::Scene::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(EXAMPLE_SCENE))
        .unwrap()
        .frame_count()
}

fn assert_shard_frames(frames: &[usize], index: usize, count: usize) {
    let expected: Vec<usize> = (0..example_frame_count())
        .filter(|f| f % count == index)
        .collect();
    assert!(!expected.is_empty());
    assert_eq!(frames, expected, "shard {index}/{count}");
}

#[test]
fn the_slurm_recipe_is_a_valid_array_job_gridrt_accepts() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/slurm.sbatch");
    let script = std::fs::read_to_string(path).unwrap();
    assert!(
        script.starts_with("#!"),
        "a batch script starts with a shebang"
    );
    let directives: BTreeMap<&str, &str> = script
        .lines()
        .filter_map(|line| line.strip_prefix("#SBATCH "))
        .map(|d| d.trim().split_once('=').unwrap_or((d.trim(), "")))
        .collect();
    for known in directives.keys() {
        assert!(
            known.starts_with("--"),
            "#SBATCH {known}: long options only"
        );
    }
    let (first, last) = directives["--array"].split_once('-').unwrap();
    let (first, last): (usize, usize) = (first.parse().unwrap(), last.parse().unwrap());
    let tasks = last - first + 1;
    assert_eq!(first, 0, "array task ids are the shard numbers from 0");
    let commands: Vec<&str> = script
        .lines()
        .filter(|line| line.trim_start().starts_with("gridrt "))
        .collect();
    assert_eq!(commands.len(), 1);
    for task in [0, tasks - 1] {
        let id = task.to_string();
        let words = expand_words(
            commands[0],
            &[("SCENE", EXAMPLE_SCENE), ("SLURM_ARRAY_TASK_ID", &id)],
        );
        let shard = &words[words.iter().position(|w| w == "--shard").unwrap() + 1];
        assert_eq!(
            shard,
            &format!("{task}/{tasks}"),
            "one shard per array task"
        );
        assert_shard_frames(&dry_run_frames(&words), task, tasks);
    }
}

#[test]
fn the_kubernetes_recipe_is_a_valid_indexed_job_gridrt_accepts() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/k8s-indexed-job.yaml");
    let job: serde_yaml::Value =
        serde_yaml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(job["apiVersion"], "batch/v1");
    assert_eq!(job["kind"], "Job");
    let spec = &job["spec"];
    assert_eq!(spec["completionMode"], "Indexed");
    let completions = spec["completions"].as_u64().unwrap() as usize;
    assert!(spec["parallelism"].as_u64().unwrap() >= 1);
    assert_eq!(spec["template"]["spec"]["restartPolicy"], "Never");
    let container = &spec["template"]["spec"]["containers"][0];
    assert!(container["image"].as_str().is_some());
    let command: Vec<&str> = container["command"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(command, ["sh", "-c"]);
    let script = container["args"][0].as_str().unwrap();
    // The container's own variables, then the test's: the example scene stands in for the
    // mounted one.
    let env: Vec<(String, String)> = container["env"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|v| {
            (
                v["name"].as_str().unwrap().to_string(),
                v["value"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert!(env.iter().any(|(name, _)| name == "SCENE"));
    for index in [0, completions - 1] {
        let id = index.to_string();
        let words = expand_words(
            script,
            &[("SCENE", EXAMPLE_SCENE), ("JOB_COMPLETION_INDEX", &id)],
        );
        let shard = &words[words.iter().position(|w| w == "--shard").unwrap() + 1];
        assert_eq!(
            shard,
            &format!("{index}/{completions}"),
            "one shard per index"
        );
        assert_shard_frames(&dry_run_frames(&words), index, completions);
    }
}

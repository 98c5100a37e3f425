//! `flowbench.observe` (docs/python.md): what it returns is what a real episode's first model
//! call is handed. A sealed plugin run through `flowbench run` writes its first `predict`'s
//! inputs to a file; `observe` for the same task, trial, seed and backend must give the same
//! arrays, bit for bit, its `predict` must call a model with them again, and its oracle flow must
//! be the flow the oracle acts on at that step of the same episode.

use crate::util::{api_script, flowbench, root, scratch};

const SCRIPT: &str = r#"
import json
import sys
import numpy as np
import flowbench

sys.path.insert(0, sys.argv[1])
from record_first import RecordFirst

recorded, again_path, flows = sys.argv[2], sys.argv[3], sys.argv[4]
obs = flowbench.observe("drawer-close", 0, backend="mujoco", seed=3)
rec = np.load(recorded)

def same(name, a, b):
    a, b = np.asarray(a), np.asarray(b)
    ok = a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    print("same" if ok else "DIFFERENT", name, a.dtype, a.shape, b.dtype, b.shape)

for name in ("scene", "query", "instruction", "horizon"):
    same(name, getattr(obs, name), rec[name])
for key, value in obs.context.items():
    same(key, value, rec[key])
print("keys", sorted(obs.context) == sorted(set(rec.files) - {"scene", "query", "instruction", "horizon", "rng_draws"}))
same("rng", obs.rng().random(4), rec["rng_draws"])
obs.predict(RecordFirst(again_path))
again = np.load(again_path)
print("predict", all(np.array_equal(again[k], rec[k]) and again[k].dtype == rec[k].dtype for k in rec.files))
first = json.loads(open(flows).readline())
same("oracle_flow", obs.oracle_flow, np.array(first["flow"]))
same("oracle_query", obs.query, np.array(first["query"]))
print("step", obs.step, first["step"])
try:
    flowbench.observe("drawer-closed", 0)
except flowbench.ObserveError as e:
    print("refused", e)
"#;

#[test]
fn observe_returns_what_a_real_episodes_first_model_call_is_handed() {
    let dir = scratch("observe");
    let recorded = dir.join("recorded.npz");
    let plugin = root().join("tests/plugins/record_first.py");
    let cfg = dir.join("record.yaml");
    std::fs::write(
        &cfg,
        format!(
            "run:\n  model: {{kind: python, path: {}, class: RecordFirst, kwargs: {{out: {}}}}}\n",
            plugin.display(),
            recorded.display()
        ),
    )
    .unwrap();
    let episode = ["--tasks", "drawer-close", "--trials", "1", "--seed", "3", "--backend", "mujoco", "--jobs", "1"];
    let run = dir.join("run");
    let (code, text) = flowbench(&[&["run", "--config", cfg.to_str().unwrap(), "--out", run.to_str().unwrap()], &episode[..]].concat());
    assert_eq!(code, 0, "{text}");
    assert!(recorded.is_file(), "the plugin recorded its first call: {text}");
    let oracle = dir.join("oracle");
    let (code, text) = flowbench(
        &[&["run", "--model", "oracle", "--set", "run.record_flows=true", "--out", oracle.to_str().unwrap()], &episode[..]].concat(),
    );
    assert_eq!(code, 0, "{text}");
    std::fs::write(dir.join("check.py"), SCRIPT).unwrap();
    let out = api_script(&dir, "check.py")
        .args([plugin.parent().unwrap(), &recorded, &dir.join("again.npz"), &oracle.join("flows.jsonl")])
        .output()
        .expect("the script runs");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{stderr}{stdout}");
    let compared: Vec<&str> = stdout.lines().filter(|l| l.starts_with("same") || l.starts_with("DIFFERENT")).collect();
    // scene, query, instruction, horizon, the 7 context keys, the rng and the oracle's flow and query.
    assert_eq!(compared.len(), 14, "{stdout}");
    assert!(compared.iter().all(|l| l.starts_with("same ")), "{stdout}");
    for line in ["keys True", "predict True", "step 1 1"] {
        assert!(stdout.lines().any(|l| l == line), "{line}: {stdout}");
    }
    assert!(stdout.contains("refused flowbench observe failed (error: unknown task `drawer-closed`"), "{stdout}");
}

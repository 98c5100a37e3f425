//! `leaderboard` on runs written the way `run` writes them: runs evaluated alike are ranked
//! together and the others apart, equal k/n share a rank, a run of nothing but model errors is
//! not ranked, the paper's row covers each group's own tasks, model notes are read, skipped
//! folders are named, text from results is escaped; the HTML page loads in headless Chromium
//! without script errors, draws its figures, sorts when a column is clicked, and is screenshotted
//! (the test prints where); a model named like a script, with notes, a task id and a video path
//! built to inject markup, a `javascript:` link or a script, shows as text there and in the
//! Markdown, and a `javascript:` link in the notes is refused.

use std::path::{Path, PathBuf};
use std::process::Command;

use flowbench::judge::failure::FailureLabel;
use flowbench::report::run_summary::{read_run, write_summary};
use flowbench::results::record::EpisodeRecord;
use flowbench::results::store::Store;

use crate::util::{flowbench, root, scratch};

fn write_run(dir: &Path, model: &str, beta: f64, tweak: impl Fn(&mut EpisodeRecord)) -> PathBuf {
    write_run_of(dir, model, beta, |_| true, tweak)
}

/// A run of `model` from the frozen oracle run's episodes that `keep` keeps, each changed by
/// `tweak`, with its summary.
fn write_run_of(dir: &Path, model: &str, beta: f64, keep: impl Fn(&EpisodeRecord) -> bool, tweak: impl Fn(&mut EpisodeRecord)) -> PathBuf {
    let base = read_run(&root().join("tests/fixtures/oracle-mujoco-run")).unwrap();
    let config = serde_json::json!({"run": {"model": model, "trials": 10}, "policy": {"beta": beta}});
    let mut store = Store::create(dir, &config).unwrap();
    for mut r in base.episodes.into_iter().filter(|r| keep(r)) {
        r.model = model.to_string();
        tweak(&mut r);
        store.append(&r).unwrap();
    }
    let mut provenance = base.summary.provenance;
    provenance.model = model.to_string();
    drop(store);
    write_summary(dir, provenance, &[], "joint").unwrap();
    dir.to_path_buf()
}

/// Chromium's headless run of `page` with `what` (`--dump-dom`, `--screenshot=PATH`): its
/// stdout, and its own log.
fn headless(page: &Path, fragment: &str, profile: &Path, what: &[&str]) -> (String, String) {
    let out = Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            &format!("--user-data-dir={}", profile.display()),
        ])
        .args(what)
        .arg(format!("file://{}{fragment}", page.display()))
        .output()
        .expect("chromium runs (make setup installs Debian's chromium)");
    (String::from_utf8_lossy(&out.stdout).to_string(), String::from_utf8_lossy(&out.stderr).to_string())
}

/// Chromium's DOM of `page` after its scripts ran, and Chromium's own log.
fn headless_dom(page: &Path, fragment: &str, profile: &Path) -> (String, String) {
    headless(page, fragment, profile, &["--dump-dom"])
}

/// The shown model names of the first ranked table's rows, top to bottom.
fn ranked_models(dom: &str) -> Vec<String> {
    let body = &dom[dom.find("<tbody class=\"ranked\">").expect("a ranked table")..];
    let body = &body[..body.find("</tbody>").unwrap()];
    let unescape = |s: &str| s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&amp;", "&");
    body.split("data-key=\"model\" data-sort=\"").skip(1).map(|s| unescape(&s[..s.find('"').unwrap()])).collect()
}

/// The HTML of the first element with `class="CLASS` (up to the end of the first `close` after it).
fn first<'a>(dom: &'a str, class: &str, close: &str) -> &'a str {
    let at = dom.find(&format!("class=\"{class}")).unwrap_or_else(|| panic!("no class {class}"));
    let end = dom[at..].find(close).unwrap_or_else(|| panic!("no {close} after {class}"));
    &dom[at..at + end]
}

/// The runs: a privileged pair, two plugins tied at 8 of 10 per task, a third, one that only
/// raised; one with another β and one on 4 tasks (groups of their own); an unfinished run.
fn write_runs(runs: &Path, unsafe_name: &str) {
    write_run(&runs.join("a-oracle"), "oracle", 0.1, |_| {});
    write_run(&runs.join("b-noisy"), "noisy:sigma=2", 0.1, |r| {
        r.success = r.success && r.trial < 5;
        r.ade_cm = Some(3.0);
    });
    write_run(&runs.join("c-plugin"), unsafe_name, 0.1, |r| {
        r.success = r.success && r.trial < 8;
        r.ade_cm = Some(2.0);
    });
    std::fs::write(runs.join("c-plugin/notes.yaml"), "name: My <b>model</b>\nlink: https://example.org/m?a=1&b=2\nparams: 1200000\n")
        .unwrap();
    write_run(&runs.join("d-plugin"), "python:other.py:Other", 0.1, |r| {
        r.success = r.success && r.trial < 8;
        r.ade_cm = Some(6.0);
    });
    std::fs::write(runs.join("models.yaml"), "\"python:other.py:Other\":\n  name: Other\n  params: 0\n").unwrap();
    write_run(&runs.join("f-third"), "python:third.py:Third", 0.1, |r| {
        r.success = r.success && r.trial < 3;
        r.ade_cm = Some(4.0);
    });
    write_run(&runs.join("g-broken"), "python:broken.py:Broken", 0.1, |r| {
        r.success = false;
        r.failure = Some(FailureLabel::ModelError);
        r.ade_cm = None;
    });
    write_run(&runs.join("e-other-beta"), "oracle", 1.0, |_| {});
    let four = ["mug-putdown", "safe-open", "drawer-close", "toycar-push"];
    write_run_of(&runs.join("h-four-tasks"), "python:other.py:Other", 0.1, |r| four.contains(&r.task.as_str()), |_| {});
    let half = runs.join("i-unfinished");
    std::fs::create_dir_all(&half).unwrap();
    std::fs::write(half.join("config.json"), "{}").unwrap();
    std::fs::write(half.join("episodes.jsonl"), "{}\n{}\n").unwrap();
}

#[test]
fn the_leaderboard_ranks_charts_and_sorts_in_a_browser_and_is_screenshotted() {
    let dir = scratch("leaderboard");
    let runs = dir.join("runs");
    let unsafe_name = "python:<script>alert(1)</script>.py:MyModel";
    write_runs(&runs, unsafe_name);
    let out = dir.join("board");
    let (code, text) = flowbench(&["leaderboard", runs.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");

    let md = std::fs::read_to_string(out.join("leaderboard.md")).unwrap();
    // Three groups: β = 0.1 on 18 tasks (six runs), β = 1 apart, and the 4-task run apart.
    assert_eq!(md.matches("\n## Runs on mujoco").count(), 3, "{md}");
    let at = |needle: &str| md.find(needle).unwrap_or_else(|| panic!("no `{needle}` in\n{md}"));
    // The two plugins tie at 1 and the next is 3rd; the privileged runs stand under them, and the
    // run that only raised comes last, unranked, with every episode in the model-error column.
    let (c, d) = (at("| 1 | [My \\<b\\>model\\</b\\>](<https://example.org/m?a=1&b=2>) |"), at("| 1 | Other |"));
    let third = at("| 3 | python:third.py:Third |");
    let (oracle, noisy) = (at("| — | oracle [privileged] | 170/180"), at("| — | noisy:sigma=2 [privileged] |"));
    let broken = at("| — | python:broken.py:Broken | 0/180 (0%) | [0%, 2%] | 0% | 180 |");
    assert!(c.max(d) < third && third < oracle && oracle < noisy && noisy < broken, "{md}");
    assert!(md.contains("| 1.2M |") && md.contains("| model errors |"), "{md}");
    assert!(md.contains("*paper (real robot)* | 146/180 (81%)"), "{md}");
    // The 4-task group sets the paper's own 4 tasks beside it, not the pooled 146/180.
    assert!(md.contains("*paper (real robot), the same 4 tasks* | 33/40 (83%)"), "{md}");
    assert_eq!(md.matches("146/180").count(), 2, "the 18-task groups only: {md}");
    assert!(md.contains("| clothes-fold† |") && md.contains("† assisted_grasp"), "{md}");
    assert!(md.contains("privileged: the model reads simulator state"), "{md}");
    let half = runs.join("i-unfinished").display().to_string();
    assert!(md.contains(&format!("- `{half}`: no summary.json: a run that did not finish (2 episodes recorded)")), "{md}");

    let html = std::fs::read_to_string(out.join("leaderboard.html")).unwrap();
    assert!(!html.contains("<script>alert(1)") && html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    assert!(html.contains("My &lt;b&gt;model&lt;/b&gt;") && html.contains("href=\"https://example.org/m?a=1&amp;b=2\""));
    // Offline: nothing is fetched.
    assert!(!html.contains(" src=") && !html.contains("<link") && !html.contains("@import"), "the page loads nothing");

    let page = out.join("leaderboard.html");
    let (dom, log) = headless_dom(&page, "", &dir.join("profile-1"));
    assert!(!dom.contains("data-script-error=\"") && !log.contains("Uncaught"), "script error:\n{log}");
    let ranked = ranked_models(&dom);
    assert_eq!(ranked.len(), 3, "only models that see the observation and answered are ranked: {ranked:?}");
    // The first group's figures: six runs and the paper's row as bars, the five runs with an ADE
    // as points, and a heatmap row per run and the paper's, 18 cells each.
    let chart = first(&dom, "chart success-chart", "</svg>");
    assert_eq!(chart.matches("<g class=\"bar ").count(), 7, "{chart}");
    assert_eq!(chart.matches("class=\"bar k-errors\"").count(), 1);
    let scatter = first(&dom, "chart ade-scatter", "</svg>");
    assert_eq!(scatter.matches("<g class=\"point ").count(), 5, "{scatter}");
    let heat = first(&dom, "heatmap", "</table>");
    assert_eq!((heat.matches("<tr class=").count(), heat.matches("<td class=\"heat\"").count()), (7, 7 * 18), "{heat}");
    assert!(dom.contains("class=\"mark m-privileged\"") && dom.contains("Skipped folders"));
    // Clicking the ADE header sorts the ranked rows by ADE, largest first.
    let (dom, log) = headless_dom(&page, "#click=ade_cm", &dir.join("profile-2"));
    assert!(!dom.contains("data-script-error=\""), "{log}");
    assert_eq!(ranked_models(&dom), ["Other", "python:third.py:Third", "My <b>model</b>"]);
    assert!(dom.contains("sorted-desc"));

    // A screenshot, for a person to look at (not committed): a PNG the width of the window.
    let shot = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("leaderboard.png");
    let _ = std::fs::remove_file(&shot);
    let (_, log) = headless(&page, "", &dir.join("profile-3"), &[&format!("--screenshot={}", shot.display()), "--window-size=1400,4200"]);
    let png = std::fs::read(&shot).unwrap_or_else(|e| panic!("no screenshot at {}: {e}\n{log}", shot.display()));
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG: {}", shot.display());
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 1400, "the PNG's width");
    println!("leaderboard screenshot: {}", shot.display());
}

/// Markdown without its code spans, each backslash-escaped character replaced by `·`: what a
/// renderer reads as markup, if anything.
fn markdown_prose(md: &str) -> String {
    let chars: Vec<char> = md.chars().collect();
    let (mut out, mut i) = (String::new(), 0);
    while i < chars.len() {
        match chars[i] {
            '\\' if i + 1 < chars.len() && chars[i + 1].is_ascii_punctuation() => {
                out.push('·');
                i += 2;
            }
            '`' => {
                let n = chars[i..].iter().take_while(|c| **c == '`').count();
                let fence: String = "`".repeat(n);
                let rest: String = chars[i + n..].iter().collect();
                // The span ends at the next run of exactly n backticks; without one, the
                // backticks are text.
                let close = (0..rest.len())
                    .filter(|&j| rest.is_char_boundary(j))
                    .find(|&j| rest[j..].starts_with(&fence) && !rest[j + n..].starts_with('`') && (j == 0 || !rest[..j].ends_with('`')));
                match close {
                    Some(j) => i += n + rest[..j].chars().count() + n,
                    None => {
                        out.push_str(&fence);
                        i += n;
                    }
                }
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    out
}

/// Text that runs if any of it is read as markup: each payload marks the page (`data-pwned`) or
/// would be a `javascript:` link.
const INJECTED_NAME: &str = "[x](javascript:alert(1)) <img src=x onerror=\"document.body.setAttribute('data-pwned','img')\"> \
     \"'><svg onload=\"document.body.setAttribute('data-pwned','svg')\"></svg> <a href=\"javascript:alert(3)\">y</a> \
     <script>document.body.setAttribute('data-pwned','script')</script> `code` *em* | cell";

#[test]
fn a_model_named_like_a_script_shows_as_text_in_a_browser_and_in_the_markdown() {
    let dir = scratch("leaderboard-injection");
    let (runs, out) = (dir.join("runs"), dir.join("board"));
    // A model string that is a script, shown as the model's name (no notes name it)...
    write_run(&runs.join("a-script"), "<script>alert(1)</script>", 0.1, |r| r.success = r.success && r.trial < 6);
    std::fs::write(runs.join("models.yaml"), "\"<script>alert(1)</script>\":\n  params: 7\n").unwrap();
    // ...and one whose notes' name, a task id and a video path carry markup, a script and links.
    let evil_task = "toycar-push<svg onload=\"document.body.setAttribute('data-pwned','task')\">";
    write_run(&runs.join("b-notes"), "python:evil.py:Evil", 0.1, |r| {
        if r.task == "toycar-push" {
            r.task = evil_task.to_string();
        }
        // Relative to the board's folder this path is `javascript:alert(4)`.
        r.video = (r.trial == 0).then(|| "../../board/javascript:alert(4)".to_string());
    });
    let name_yaml = serde_json::to_string(INJECTED_NAME).unwrap();
    std::fs::write(runs.join("b-notes/notes.yaml"), format!("name: {name_yaml}\nlink: https://example.org/evil\n")).unwrap();
    let (code, text) = flowbench(&["leaderboard", runs.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{text}");

    let page = out.join("leaderboard.html");
    let (dom, log) = headless_dom(&page, "", &dir.join("profile"));
    assert!(dom.contains("<h1>flowbench leaderboard</h1>"), "the page loaded: {log}");
    assert!(!dom.contains("data-script-error=\"") && !log.contains("Uncaught"), "script error:\n{log}");
    // No payload ran: nothing marked the page.
    assert!(!dom.contains("data-pwned=\""), "an injected handler or script ran:\n{dom}");
    // The only script element is the page's own, and no injected element exists.
    assert_eq!(dom.matches("<script").count(), 1, "{dom}");
    assert!(!dom.contains("<img") && !dom.contains("<a href=\"javascript:") && !dom.contains("<svg onload"), "{dom}");
    // No link anywhere goes to a scheme other than the web's: the notes' own link, the video's
    // path as a relative file, the percent-encoded colon making `javascript:` a file name.
    let hrefs: Vec<&str> = dom.split("<a href=\"").skip(1).map(|s| &s[..s.find('"').unwrap()]).collect();
    assert!(hrefs.contains(&"https://example.org/evil") && hrefs.contains(&"javascript%3Aalert%284%29"), "{hrefs:?}");
    assert!(hrefs.iter().all(|h| !h.to_ascii_lowercase().starts_with("javascript:")), "{hrefs:?}");
    // The literal text is on the page, as text: in the table, the figures' labels and the heatmap.
    assert!(dom.matches("&lt;script&gt;alert(1)&lt;/script&gt;").count() >= 4, "{dom}");
    assert!(dom.contains("[x](javascript:alert(1)) &lt;img src=x onerror=\"document.body.setAttribute('data-pwned','img')\"&gt;"), "{dom}");
    assert!(dom.contains("toycar-push&lt;svg onload="), "the task id as text: {dom}");

    let md = std::fs::read_to_string(out.join("leaderboard.md")).unwrap();
    // In the Markdown the same text is escaped: no link, image, raw HTML, code span or cell end.
    assert!(md.contains("| \\<script\\>alert(1)\\</script\\> |"), "{md}");
    assert!(md.contains("[\\[x\\](javascript:alert(1)) \\<img src=x onerror=\"document.body"), "{md}");
    assert!(md.contains("\\`code\\` \\*em\\* \\| cell](<https://example.org/evil>)"), "{md}");
    assert!(md.contains("toycar-push\\<svg onload="), "{md}");
    assert!(md.contains("](<javascript%3Aalert%284%29>)"), "{md}");
    // Outside code spans (the provenance's model strings) nothing unescaped is left.
    let text = markdown_prose(&md);
    for raw in ["[x]", "<script", "<img", "<svg", "<a href", "](javascript", "`code`", "*em*", "| cell"] {
        assert!(!text.contains(raw), "`{raw}` unescaped in\n{md}");
    }
    assert!(md.contains("model `<script>alert(1)</script>`"), "a code span shows it literally: {md}");

    // A `javascript:` link in the notes is refused, naming the file and the field.
    std::fs::write(runs.join("b-notes/notes.yaml"), "link: javascript:alert(1)\n").unwrap();
    let (code, text) = flowbench(&["leaderboard", runs.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!((code, text.trim().lines().count()), (2, 1), "{text}");
    assert!(text.contains("link: `javascript:alert(1)` is not a web address") && text.contains("notes.yaml"), "{text}");
}

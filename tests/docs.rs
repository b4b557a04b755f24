//! Issue 14 items 3 and 12: the model is documented in docs/model.md, which the README and
//! the code cite (not the design notes' MODEL.md); the README says how to call kedopt.

use std::path::Path;

fn read(p: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(p)).unwrap()
}

#[test]
fn docs_model_md_holds_the_model_and_is_cited() {
    let m = read("docs/model.md");
    for s in [
        "85.93, 109.07, 118.09, 123.94, 129.88, 249.58",
        "22.318 kg",
        "121",
        "x_A = r2 + c_A",
        "G = 7.94e10",
        "`link`",
        "acos(w_z) <= 30 deg",
    ] {
        assert!(m.contains(s), "docs/model.md lacks {s:?}");
    }
    assert!(read("README.md").contains("docs/model.md"));
    // Our files cite docs/model.md; src/analysis is another team's and not checked here.
    for f in [
        "README.md",
        "studies/paper.toml",
        "src/mechanism/design.rs",
        "src/mechanism/mod.rs",
        "src/run/describe.rs",
        "src/study/mod.rs",
        "src/report/render.rs",
        "tools/frame_check/README.md",
    ] {
        assert!(!read(f).contains("MODEL.md"), "{f} still cites MODEL.md");
    }
}

#[test]
fn readme_says_how_to_put_kedopt_on_path() {
    let r = read("README.md");
    assert!(
        r.contains("cargo install --path ."),
        "README: cargo install"
    );
    assert!(
        r.contains("./target/release/kedopt"),
        "README: the built binary"
    );
}

/// Issue 20 item 7: the study schema the README shows is a study `kedopt validate` accepts
/// (it had `compare_slenderness` equal to `min_slenderness`, which validate refuses).
#[test]
fn readme_example_study_validates() {
    let readme = read("README.md");
    let start = readme
        .find("```toml\n[study]")
        .expect("the README shows a study file");
    let body = &readme[start + "```toml\n".len()..];
    let toml = &body[..body.find("```").unwrap()];
    let dir = std::env::temp_dir().join(format!("kedopt-readme-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("readme.toml");
    std::fs::write(&f, toml).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_kedopt"))
        .arg("validate")
        .arg(&f)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains(": ok (optimise study"), "{err}");
}

//! `scripts/install-lavapipe.sh --print-backports-source FILE...`: the bookworm-backports entry
//! the installer would write, derived from apt source files (one-line `.list` and deb822
//! `.sources`), checked against the entries written out by hand for sample files. Installs
//! nothing and reads no file of the machine's own apt configuration.

use std::path::{Path, PathBuf};
use std::process::Command;

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/install-lavapipe.sh")
}

fn print_source(files: &[(&str, &str)]) -> (bool, String, String) {
    let dir = std::env::temp_dir().join(format!(
        "hevx-lavapipe-{}-{}",
        std::process::id(),
        files[0].0
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let paths: Vec<PathBuf> = files
        .iter()
        .map(|(name, text)| {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect();
    let out = Command::new("bash")
        .arg(script())
        .arg("--print-backports-source")
        .args(&paths)
        .output()
        .expect("bash runs");
    std::fs::remove_dir_all(&dir).ok();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).trim().to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn one_line_entry_keeps_mirror_and_key() {
    let list = "# mirror\n\
        deb-src http://mirror.example/debian bookworm main\n\
        deb http://security.example/debian-security bookworm-security main\n\
        deb [arch=amd64 signed-by=/usr/share/keyrings/k.gpg] http://mirror.example/debian bookworm main contrib # note\n";
    let (ok, out, err) = print_source(&[("a.list", list)]);
    assert!(ok, "{err}");
    assert_eq!(
        out,
        "deb [signed-by=/usr/share/keyrings/k.gpg] http://mirror.example/debian bookworm-backports main"
    );
}

#[test]
fn one_line_entry_without_options() {
    let (ok, out, err) = print_source(&[(
        "b.list",
        "deb http://plain.example/debian bookworm contrib main\n",
    )]);
    assert!(ok, "{err}");
    assert_eq!(
        out,
        "deb http://plain.example/debian bookworm-backports main"
    );
}

#[test]
fn deb822_stanza_with_continuation_lines() {
    let sources = "Types: deb\n\
        URIs: http://other.example/debian\n\
        Suites: bookworm bookworm-updates\n\
        Components: contrib\n\
        \n\
        # the one with main\n\
        Types: deb deb-src\n\
        URIs: http://m822.example/debian\n  http://second.example/debian\n\
        Suites: bookworm\n bookworm-updates\n\
        Components: main\n\
        Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n";
    let (ok, out, err) = print_source(&[("c.sources", sources)]);
    assert!(ok, "{err}");
    assert_eq!(
        out,
        "deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://m822.example/debian bookworm-backports main"
    );
}

#[test]
fn disabled_stanzas_and_other_suites_are_skipped() {
    let disabled = "Types: deb\nURIs: http://disabled.example/debian\nSuites: bookworm\n\
        Components: main\nEnabled: no\n";
    let backports = "deb http://x.example/debian bookworm-backports main\n";
    let (ok, out, err) = print_source(&[("d.sources", disabled), ("e.list", backports)]);
    assert!(!ok, "found {out}");
    assert!(err.contains("no bookworm `main` entry"), "{err}");
    let (ok, out, err) = print_source(&[
        ("f.sources", disabled),
        ("g.list", "deb http://later.example/debian bookworm main\n"),
    ]);
    assert!(ok, "{err}");
    assert_eq!(
        out,
        "deb http://later.example/debian bookworm-backports main"
    );
}

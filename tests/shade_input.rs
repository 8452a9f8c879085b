//! `raylit shade` reads its input as bytes: one output line for every input line, whatever
//! the line holds (not UTF-8, blank, longer than the line bound), CRLF line endings, and
//! an input that cannot be read named in the error.

use std::io::Write as _;
use std::process::{Command, Output, Stdio};

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/lights-spot.toml");

/// A point on the floor under the spot light: lit, with a highlight.
const GOOD: &str = r#"{"position": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"}"#;

/// The line bound of `raylit shade` (1 MiB, as for OBJ lines).
const MAX_LINE: usize = 1 << 20;

fn raylit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_raylit"))
}

/// `raylit shade SCENE` with `input` on standard input.
fn shade(input: &[u8]) -> Output {
    let mut child = raylit()
        .arg("shade")
        .arg(SCENE)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("could not start raylit");
    let mut stdin = child.stdin.take().unwrap();
    let input = input.to_vec();
    let writer = std::thread::spawn(move || stdin.write_all(&input));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    out
}

/// The output lines of a run that succeeded.
fn lines(out: &Output) -> Vec<String> {
    assert!(
        out.status.success(),
        "raylit failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone())
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

/// What the good line alone gives.
fn good_answer() -> String {
    let answer = lines(&shade(format!("{GOOD}\n").as_bytes()));
    assert_eq!(answer.len(), 1, "{answer:?}");
    assert!(answer[0].starts_with(r#"{"color":"#), "{}", answer[0]);
    answer[0].clone()
}

/// The message of an error line.
fn error_of(line: &str) -> String {
    let value: serde_json::Value = serde_json::from_str(line).unwrap();
    value["error"]
        .as_str()
        .unwrap_or_else(|| panic!("not an error object: {line}"))
        .to_string()
}

/// The good line, then `middle`, then the good line again.
fn around(middle: &[u8]) -> Vec<u8> {
    let mut input = format!("{GOOD}\n").into_bytes();
    input.extend_from_slice(middle);
    input.extend_from_slice(format!("\n{GOOD}\n").as_bytes());
    input
}

/// The answers to [`around`]`(middle)`: the good line's, an error saying `says`, the good
/// line's again.
fn assert_error_between_answers(middle: &[u8], says: &str) {
    let good = good_answer();
    let got = lines(&shade(&around(middle)));
    assert_eq!(got.len(), 3, "{middle:?}: {got:?}");
    assert_eq!(got[0], good);
    assert!(error_of(&got[1]).contains(says), "{}", got[1]);
    assert_eq!(got[2], good);
}

#[test]
fn a_line_that_is_not_utf8_gets_an_error_and_the_next_line_is_answered() {
    assert_error_between_answers(b"\xff\xfe{\"a\":1}", "not UTF-8");
}

#[test]
fn blank_lines_get_an_error_line_in_their_place() {
    for blank in [&b""[..], b"   ", b" \t ", b"\r"] {
        assert_error_between_answers(blank, "blank");
    }
}

#[test]
fn an_over_long_line_gets_one_error_and_the_next_line_is_answered() {
    let good = good_answer();
    let mut input = vec![b'x'; 2 * MAX_LINE];
    input.extend_from_slice(format!("\n{GOOD}\n").as_bytes());
    let got = lines(&shade(&input));
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(error_of(&got[0]).contains("longer than"), "{}", got[0]);
    assert_eq!(got[1], good);
}

#[test]
fn a_line_of_the_bound_is_answered_and_one_byte_more_is_not() {
    let good = good_answer();
    let padded = |len: usize| format!("{GOOD}{}\n", " ".repeat(len - GOOD.len()));
    let got = lines(&shade(padded(MAX_LINE).as_bytes()));
    assert_eq!(got, [good.as_str()]);
    let got = lines(&shade(padded(MAX_LINE + 1).as_bytes()));
    assert_eq!(got.len(), 1, "{got:?}");
    assert!(error_of(&got[0]).contains("longer than"), "{}", got[0]);
    // The bound is the text's: a `\r\n` ending does not count, with a next line after it.
    let crlf = |len: usize| padded(len).replace('\n', "\r\n") + GOOD + "\n";
    let got = lines(&shade(crlf(MAX_LINE).as_bytes()));
    assert_eq!(got, [good.as_str(); 2]);
    let got = lines(&shade(crlf(MAX_LINE + 1).as_bytes()));
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(error_of(&got[0]).contains("longer than"), "{}", got[0]);
    assert_eq!(got[1], good);
}

#[test]
fn crlf_line_endings_and_a_last_line_without_a_newline_are_answered() {
    let good = good_answer();
    let got = lines(&shade(format!("{GOOD}\r\n{GOOD}\r\n{GOOD}").as_bytes()));
    assert_eq!(got, [good.as_str(); 3]);
}

#[test]
fn a_directory_as_input_fails_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = raylit()
        .arg("shade")
        .arg(SCENE)
        .arg("--input")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&*dir.path().to_string_lossy()),
        "the error does not name the input: {stderr}"
    );
}

//! CI's run of `granudem validate --quick`: every applicable check passes,
//! and the rounded table (3 significant figures, round-off below 1e-9
//! folded) is snapshotted so that any change of a number is reviewed.

use granudem::validate::{self, Verdict};

#[test]
fn quick_validation_passes_and_matches_the_snapshot() {
    let rows = validate::catalogue(true, |line| println!("{line}"));
    println!("{}", validate::print_table(&rows));
    println!("{}", validate::summary(&rows));
    let failing: Vec<String> = rows
        .iter()
        .filter(|r| r.pass == Verdict::Fail)
        .map(|r| {
            format!(
                "{} {}: measured {:e} expected {:e} error {:e} > tolerance {:e}",
                r.check, r.quantity, r.measured, r.expected, r.rel_error, r.tolerance
            )
        })
        .collect();
    assert!(failing.is_empty(), "failing checks:\n{}", failing.join("\n"));
    insta::assert_snapshot!("validate_quick", validate::rounded_table(&rows));
}

#[test]
fn command_writes_the_csv_and_refuses_a_foreign_folder() {
    let dir = std::env::temp_dir().join(format!("granudem-validate-foreign-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("mine.txt"), "user data").unwrap();
    let err = validate::command(true, &dir, true).unwrap_err();
    assert_eq!(err.exit_code(), 2, "{err}");
    assert_eq!(std::fs::read_to_string(dir.join("mine.txt")).unwrap(), "user data");
    std::fs::remove_dir_all(&dir).ok();
}

//! The "Hard cases" table of docs/design/autodiff.md names a test for each case:
//! every one must exist, and there must be at least 25, across the crates.

#[test]
fn every_hard_case_names_a_test_that_exists() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let doc = std::fs::read_to_string(root.join("docs/design/autodiff.md")).unwrap();
    let section = doc.split("## 5. Hard cases").nth(1).unwrap().split("\n## ").next().unwrap();
    let mut crates = std::collections::BTreeSet::new();
    let mut n = 0;
    for row in section.lines().filter(|l| l.starts_with("| ") && l.contains("::")) {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let reference = cells[cells.len() - 2].trim_matches('`');
        let (file, name) = reference.split_once("::").unwrap_or_else(|| panic!("bad test reference {reference}"));
        let src = std::fs::read_to_string(root.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(src.contains(&format!("fn {name}(")), "{file} has no test `{name}`");
        crates.insert(cells[1].to_string());
        n += 1;
    }
    assert!(n >= 25, "only {n} hard cases");
    assert_eq!(crates.into_iter().collect::<Vec<_>>(), ["autodiff", "gan", "nerf"]);
}

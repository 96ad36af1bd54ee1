//! The README's channel table is the registry's.

#[test]
fn the_readme_channel_table_matches_the_registry() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).expect("README.md at the workspace root");
    let table = shared_types::channels::markdown_table();
    assert!(
        readme.contains(&table),
        "README.md's channel table is out of date; replace it with the output of `cargo run -p shared-types --example channel_table`:\n{table}"
    );
}

fn main() { print!("{}", shared_types::channels::markdown_table()); }

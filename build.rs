//! `sqlx::migrate!` embeds `migrations/` at compile time: rebuild when a migration is added
//! or changed (cargo only watches the sources it knows of).
fn main() {
    println!("cargo:rerun-if-changed=migrations");
}

//! `cargo run -p codegen --example dump -- MODEL.json [OUT.rs]`: generate one model, print the
//! report as JSON, optionally write the source (for inspecting the generator's output).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        return Err("usage: dump MODEL.json [OUT.rs]".into());
    };
    let g = codegen::generate_file(std::path::Path::new(path))?;
    if let Some(out) = args.get(2) {
        std::fs::write(out, &g.source)?;
    }
    println!("{}", serde_json::to_string_pretty(&g.report)?);
    Ok(())
}

//! `cargo bench`: the same side-by-side throughput table as `vibrodem bench`.

fn main() {
    let gpu = vibrodem::gpu::Gpu::new(None).unwrap_or_else(|e| panic!("{e:#}"));
    let steps = std::env::var("VIBRODEM_BENCH_STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let rows = vibrodem::bench::run(&gpu, steps).unwrap_or_else(|e| panic!("{e:#}"));
    print!("{}", vibrodem::bench::table(&gpu, &rows));
}

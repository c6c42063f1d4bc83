// 2026-12-18 session 7: the cost of one rayon pass over 19 blocks on 2 threads (bench A has 19 blocks of 256).
// Run: a cargo project with rayon = "1.12", this as src/main.rs, cargo run --release. Output in rayon-join-1218g.txt.
use rayon::prelude::*;
use std::time::Instant;
fn main() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let mut data = vec![0.0f64; 19 * 256];
    pool.install(|| {
        for work in [0usize, 50, 200] {
            let reps = 20000;
            let t = Instant::now();
            for r in 0..reps {
                data.par_chunks_mut(256).for_each(|c| {
                    for (k, x) in c.iter_mut().enumerate().take(work.max(1)) {
                        *x += (r + k) as f64 * 1e-9;
                    }
                });
            }
            let per = t.elapsed().as_secs_f64() / reps as f64 * 1e6;
            println!("par_chunks 19 blocks, work {work}: {per:.2} us per pass");
            let t = Instant::now();
            for _ in 0..reps {
                rayon::broadcast(|_| std::hint::black_box(1));
            }
            println!("broadcast: {:.2} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
        }
    });
    println!("{}", data[7]);
}

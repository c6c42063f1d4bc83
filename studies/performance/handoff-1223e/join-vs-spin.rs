use std::sync::atomic::{AtomicU64, AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;
fn work(n: u64) -> u64 { let mut x = 1u64; for i in 0..n { x = x.wrapping_mul(6364136223846793005).wrapping_add(i); } x }
fn main() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let sink = Arc::new(AtomicU64::new(0));
    let reps = 20000;
    for &n in &[1000u64, 10000, 40000] {
        let one = { let t = Instant::now(); for _ in 0..reps { sink.fetch_add(work(n), Ordering::Relaxed); } t.elapsed().as_secs_f64() / reps as f64 * 1e9 };
        let g1 = { let t = Instant::now(); for _ in 0..reps { sink.fetch_add(work(2000), Ordering::Relaxed); } t.elapsed().as_secs_f64() / reps as f64 * 1e9 };
        let rj = pool.install(|| { let t = Instant::now(); for _ in 0..reps {
            let (a, b) = rayon::join(|| work(n), || work(n)); sink.fetch_add(a ^ b ^ work(2000), Ordering::Relaxed); }
            t.elapsed().as_secs_f64() / reps as f64 * 1e9 });
        // spin team
        let epoch = Arc::new(AtomicU64::new(0));
        let done = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let h = { let (epoch, done, stop, sink) = (epoch.clone(), done.clone(), stop.clone(), sink.clone());
            std::thread::spawn(move || { let mut seen = 0; loop {
                let e = loop { let e = epoch.load(Ordering::Acquire); if e != seen || stop.load(Ordering::Relaxed) { break e; } std::hint::spin_loop(); };
                if stop.load(Ordering::Relaxed) { break; }
                seen = e; sink.fetch_add(work(n), Ordering::Relaxed); done.store(e, Ordering::Release); } }) };
        let t = Instant::now();
        for k in 1..=reps as u64 {
            epoch.store(k, Ordering::Release);
            let a = work(n);
            while done.load(Ordering::Acquire) != k { std::hint::spin_loop(); }
            sink.fetch_add(a ^ work(2000), Ordering::Relaxed);
        }
        let sp = t.elapsed().as_secs_f64() / reps as f64 * 1e9;
        stop.store(true, Ordering::Relaxed); epoch.store(u64::MAX, Ordering::Release); h.join().unwrap();
        println!("half {one:.0} ns + serial {g1:.0}: rayon join {rj:.0} ns (overhead {:.0}), spin team {sp:.0} ns (overhead {:.0})", rj - one - g1, sp - one - g1);
    }
}

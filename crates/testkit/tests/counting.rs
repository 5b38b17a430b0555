//! The counting allocator counts this thread's allocations only, inside the closure only,
//! and nested counts add up.

use ppc_testkit::{CountingAllocator, allocations_during, is_counting};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

#[test]
fn counts_allocations_and_reallocations_inside_the_closure_only() {
    assert!(is_counting());
    let mut v: Vec<u64> = Vec::new();
    // One allocation, then growing by doubling from 4 to 64 elements: 4 reallocations.
    let n = allocations_during(|| {
        v.reserve_exact(4);
        for i in 0..64 {
            if v.len() == v.capacity() {
                v.reserve_exact(v.len());
            }
            v.push(i);
        }
    });
    assert_eq!(n, 5);
    // Freeing is not an allocation; nothing outside the closure is counted.
    assert_eq!(allocations_during(|| drop(std::mem::take(&mut v))), 0);
    let _outside = std::hint::black_box(Box::new([1u8; 10]));
    assert_eq!(allocations_during(|| {}), 0);
}

#[test]
fn nested_counts_add_up_and_other_threads_are_not_counted() {
    let mut inner = 0;
    let outer = allocations_during(|| {
        let _a = std::hint::black_box(Box::new(1u32));
        inner = allocations_during(|| {
            let _b = std::hint::black_box(Box::new(2u32));
            let _c = std::hint::black_box(Box::new(3u32));
        });
    });
    assert_eq!((inner, outer), (2, 3));
    // A thread spawned outside the closure allocates as it likes: not counted here.
    let handle = std::thread::spawn(|| {
        (0..100)
            .map(|i| vec![i as u8; 100])
            .collect::<Vec<_>>()
            .len()
    });
    let n = allocations_during(|| {
        std::thread::sleep(std::time::Duration::from_millis(20));
    });
    assert_eq!(handle.join().unwrap(), 100);
    assert_eq!(n, 0);
}

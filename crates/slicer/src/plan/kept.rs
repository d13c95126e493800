//! Results the planner keeps for the next candidates (the exact sections
//! at layer planes, the analysed contours at mid-heights): a height the
//! search met once it meets again, as the top plane or the middle of
//! candidates of other layers, or when a layer laid is measured whole.
//! The least recently used give way first, beyond a least number a worker
//! thread while they hold more than a memory budget.

use std::sync::{Arc, Mutex};

/// Values by key, least recently used first, with the memory each holds.
pub(super) struct Kept<K, V> {
    items: Mutex<Vec<(K, Arc<V>, usize)>>,
    least_per_thread: usize,
    budget: usize,
}

impl<K: PartialEq, V> Kept<K, V> {
    /// Empty; keeps `least_per_thread` a worker thread at least, and more
    /// while they hold less than `budget` bytes.
    pub(super) fn new(least_per_thread: usize, budget: usize) -> Self {
        Self {
            items: Mutex::new(Vec::new()),
            least_per_thread,
            budget,
        }
    }

    /// The value kept for `key`, now the most recently used.
    pub(super) fn get(&self, key: &K) -> Option<Arc<V>> {
        let mut items = self.items.lock().ok()?;
        let i = items.iter().position(|k| k.0 == *key)?;
        let hit = items.remove(i);
        let v = hit.1.clone();
        items.push(hit);
        Some(v)
    }

    /// Keeps `value` (holding `bytes`) for `key`.
    pub(super) fn put(&self, key: K, value: Arc<V>, bytes: usize) {
        if let Ok(mut items) = self.items.lock() {
            items.push((key, value, bytes));
            let least = self.least_per_thread * rayon::current_num_threads();
            keep_within(&mut items, least, self.budget);
        }
    }
}

/// Drops the first (least recently used) of `kept` (items with the memory
/// each holds, last) while more than `least` are kept and they hold more
/// than `budget` bytes.
fn keep_within<K, T>(kept: &mut Vec<(K, T, usize)>, least: usize, budget: usize) {
    let mut bytes: usize = kept.iter().map(|k| k.2).sum();
    let mut drop = 0;
    while kept.len() - drop > least && bytes > budget {
        bytes -= kept[drop].2;
        drop += 1;
    }
    kept.drain(..drop);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The items kept give way least recently used first, while more than
    /// the least number are kept and they hold more than the budget; the
    /// last used stays whatever its size.
    #[test]
    fn items_give_way_least_recently_used_first() {
        let budget = 1000;
        let mut kept: Vec<(f64, (), usize)> = (0..6).map(|i| (i as f64, (), 250)).collect();
        keep_within(&mut kept, 2, budget);
        let z: Vec<f64> = kept.iter().map(|k| k.0).collect();
        assert_eq!(z, [2.0, 3.0, 4.0, 5.0]);
        kept.push((6.0, (), 3 * budget));
        keep_within(&mut kept, 2, budget);
        let z: Vec<f64> = kept.iter().map(|k| k.0).collect();
        assert_eq!(z, [5.0, 6.0], "the least number kept, over the budget");
        let mut small: Vec<(f64, (), usize)> = (0..100).map(|i| (i as f64, (), 1)).collect();
        keep_within(&mut small, 2, budget);
        assert_eq!(small.len(), 100, "within the budget, all are kept");
    }

    /// A value asked for is the most recently used: it outlasts those
    /// kept after it.
    #[test]
    fn a_value_asked_for_outlasts_the_others() {
        let kept: Kept<u32, u32> = Kept::new(0, 3);
        for k in 0..3 {
            kept.put(k, Arc::new(k), 1);
        }
        assert_eq!(kept.get(&0).as_deref(), Some(&0));
        kept.put(3, Arc::new(3), 1);
        assert!(kept.get(&1).is_none(), "the least recently used went");
        assert_eq!(kept.get(&0).as_deref(), Some(&0));
        assert_eq!(kept.get(&9), None);
    }
}

//! The designs a stage has simulated, by their factor values: those of the store's `designs`
//! table replayed, every new one written to it as it finishes. The optimisation stage and a
//! polynomial-chaos run keep their simulations this way.

use std::collections::HashMap;
use std::sync::Mutex;

use super::{DesignOutcome, Store, StoreError};

/// Known outcomes keyed by the factor values' bits, and the store they are written to.
pub struct DesignMemo {
    known: Mutex<HashMap<Vec<u64>, DesignOutcome>>,
    store: Option<Mutex<Store>>,
    /// The first failed write's message, for the stage to report.
    write_error: Mutex<Option<String>>,
}

fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

impl DesignMemo {
    /// With `store`: its stored simulations known, and every new one written to it.
    pub fn new(store: Option<Store>) -> Result<DesignMemo, StoreError> {
        let known = match &store {
            Some(s) => s
                .load_designs()?
                .into_iter()
                .map(|(x, o)| (key(&x), o))
                .collect(),
            None => HashMap::new(),
        };
        Ok(DesignMemo {
            known: Mutex::new(known),
            store: store.map(Mutex::new),
            write_error: Mutex::new(None),
        })
    }

    /// The outcome known for the design `x`.
    pub fn get(&self, x: &[f64]) -> Option<DesignOutcome> {
        self.known
            .lock()
            .expect("not poisoned")
            .get(&key(x))
            .cloned()
    }

    /// Writes `outcome` of the design `x` to the store and knows it; false where the write
    /// failed (the first failure's message is kept: [`Self::take_write_error`]).
    pub fn record(&self, x: &[f64], outcome: DesignOutcome) -> bool {
        let mut written = true;
        if let Some(store) = &self.store {
            if let Err(e) = store
                .lock()
                .expect("not poisoned")
                .record_design(x, &outcome)
            {
                self.write_error
                    .lock()
                    .expect("not poisoned")
                    .get_or_insert(e.to_string());
                written = false;
            }
        }
        self.known
            .lock()
            .expect("not poisoned")
            .insert(key(x), outcome);
        written
    }

    /// Whether new outcomes are written to a store.
    pub fn stored(&self) -> bool {
        self.store.is_some()
    }

    /// The first failed write's message, once.
    pub fn take_write_error(&self) -> Option<String> {
        self.write_error.lock().expect("not poisoned").take()
    }
}

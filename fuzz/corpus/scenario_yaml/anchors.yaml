robots: &r {count: 3}
pickers: *r

pickers:
  zones: 4294967296

shift: 87600h

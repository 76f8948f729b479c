// placeholder: the dataset module lands with the capture-simulation issue

// placeholder: the capture module lands with the capture-simulation issue

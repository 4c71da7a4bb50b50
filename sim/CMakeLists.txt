# sim/ grows with its issue; nothing is built here yet.

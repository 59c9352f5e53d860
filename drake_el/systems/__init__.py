"""One Drake system per block of the letter's Fig. 1."""

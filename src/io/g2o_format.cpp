// Implemented in the io work of issue 2.

// The counting operator new of the match tests, reused so the localiser's hot path can be checked too.
#include "../match/alloc_counter.cpp"

// Linked into every executable of the AddressSanitizer build (`make check`,
// tests/check.sh) and into nothing else: dlclose does nothing, so a library
// unloaded during a run stays mapped until LeakSanitizer's check at exit.
// Mesa unloads its driver (swrast_dri.so) at eglTerminate; unmapped, the
// driver's globals no longer count as roots, so what they point to was
// reported as leaked, from "<unknown module>", which no suppression can
// name. Kept mapped, those blocks are reachable, and a real leak inside a
// library is reported with the library's name. (A library opened again
// after its dlclose is the one still loaded: its state carries over, as it
// does when another handle keeps it open.)
extern "C" int dlclose(void*) { return 0; }

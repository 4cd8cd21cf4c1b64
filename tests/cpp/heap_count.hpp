// Every heap allocation through operator new (std::vector, std::string, ..) is counted in
// heap_news. Include it in one translation unit of a test program: it replaces the global
// operator new and delete.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>

static long heap_news = 0;
void* operator new(std::size_t size) {
  ++heap_news;
  if (void* p = std::malloc(size ? size : 1)) return p;
  std::abort();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

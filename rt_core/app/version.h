/* version.h: classrt release. */
#ifndef CRT_VERSION_H
#define CRT_VERSION_H
#define CRT_VERSION "0.1.0"
#endif

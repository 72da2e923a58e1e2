/* Run a test body in a child process under a time limit, so that a hang (or
 * a crash) fails the test instead of stopping the suite: the child arms
 * alarm(), whose default action kills it; the parent reports how it ended. */
#ifndef URVM_HARNESS_BOUNDED_H
#define URVM_HARNESS_BOUNDED_H

#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

/* Run `body(arg)` in a child killed after `seconds`; the child's exit status
 * is `body`'s return value (0: passed). Returns 0 when the child exited with
 * 0, 1 otherwise (failure, hang, crash), printing which. */
static int run_bounded(const char *name, int (*body)(void *), void *arg, unsigned seconds) {
  fflush(stdout);
  fflush(stderr);
  pid_t pid = fork();
  if (pid < 0) {
    perror("fork");
    return 1;
  }
  if (pid == 0) {
    alarm(seconds);
    int rc = body(arg);
    fflush(stdout);
    fflush(stderr);
    exit(rc == 0 ? 0 : 1);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) {
    perror("waitpid");
    return 1;
  }
  if (WIFSIGNALED(status)) {
    int sig = WTERMSIG(status);
    fprintf(stderr, "FAIL %s: %s (signal %d)\n", name,
            sig == SIGALRM ? "did not return within its time bound (hang)" : "crashed", sig);
    return 1;
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    fprintf(stderr, "FAIL %s: exit status %d\n", name, WEXITSTATUS(status));
    return 1;
  }
  return 0;
}

#endif

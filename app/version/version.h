// Which build this is: the project version and the git commit it was built from ("0.1.0 (460c7cb1a2b3)",
// "+changes" for a tree with uncommitted edits, "no git" outside a checkout). Runs record it, so a result can
// be traced to the code that produced it.
#pragma once

namespace aumer::app {
const char* version();
}

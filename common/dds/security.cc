#include "common/dds/security.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <fstream>
#include <memory>
#include <stdexcept>

namespace mpog::dds {

std::string car_identity(int car, const char* role) {
  return "car" + std::to_string(car) + "-" + role;
}

SecurityFiles security_files(const std::string& dir, const std::string& identity) {
  if (dir.empty()) throw std::invalid_argument("DDS security: the PKI directory is empty");
  if (identity.empty()) {
    throw std::invalid_argument("DDS security: no identity name for this participant in '" + dir +
                                "'");
  }
  if (identity.find('/') != std::string::npos || identity == "." || identity == "..") {
    throw std::invalid_argument("DDS security: identity '" + identity +
                                "' is not a name of the PKI directory '" + dir + "'");
  }
  SecurityFiles f;
  f.dir = dir;
  f.identity = identity;
  f.ca = dir + "/ca.pem";
  f.governance = dir + "/governance.p7s";
  f.certificate = dir + "/" + identity + "/cert.pem";
  f.private_key = dir + "/" + identity + "/key.pem";
  f.permissions = dir + "/" + identity + "/permissions.p7s";
  return f;
}

namespace {

struct Free {
  void operator()(BIO* p) const { BIO_free_all(p); }
  void operator()(X509* p) const { X509_free(p); }
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
  void operator()(X509_STORE* p) const { X509_STORE_free(p); }
  void operator()(X509_STORE_CTX* p) const { X509_STORE_CTX_free(p); }
  void operator()(PKCS7* p) const { PKCS7_free(p); }
};
template <class T>
using Owned = std::unique_ptr<T, Free>;

[[noreturn]] void fail(const std::string& what, const std::string& path, const std::string& why) {
  throw std::invalid_argument("DDS security: the " + what + " '" + path + "' " + why);
}

// OpenSSL's first queued error, as text (and the queue cleared).
std::string openssl_error() {
  const unsigned long code = ERR_get_error();  // NOLINT(google-runtime-int): OpenSSL's type
  ERR_clear_error();
  if (code == 0) return "no detail from OpenSSL";
  char text[256];
  ERR_error_string_n(code, text, sizeof text);
  return text;
}

Owned<BIO> open_file(const std::string& what, const std::string& path) {
  if (!std::ifstream(path).good()) fail(what, path, "cannot be read (missing or not permitted)");
  Owned<BIO> bio(BIO_new_file(path.c_str(), "r"));
  if (!bio) fail(what, path, "cannot be opened: " + openssl_error());
  return bio;
}

Owned<X509> read_certificate(const std::string& what, const std::string& path) {
  Owned<BIO> bio = open_file(what, path);
  Owned<X509> cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) fail(what, path, "is not a PEM X.509 certificate: " + openssl_error());
  return cert;
}

Owned<X509_STORE> store_of(X509* ca) {
  Owned<X509_STORE> store(X509_STORE_new());
  if (!store || X509_STORE_add_cert(store.get(), ca) != 1) {
    throw std::runtime_error("DDS security: OpenSSL could not build a certificate store: " +
                             openssl_error());
  }
  return store;
}

void verify_certificate(const SecurityFiles& f, X509* ca, X509* cert) {
  Owned<X509_STORE> store = store_of(ca);
  Owned<X509_STORE_CTX> ctx(X509_STORE_CTX_new());
  if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert, nullptr) != 1) {
    throw std::runtime_error("DDS security: OpenSSL could not set up a verification: " +
                             openssl_error());
  }
  if (X509_verify_cert(ctx.get()) == 1) return;
  const int error = X509_STORE_CTX_get_error(ctx.get());
  std::string why = X509_verify_cert_error_string(error);
  if (error == X509_V_ERR_CERT_HAS_EXPIRED || error == X509_V_ERR_CERT_NOT_YET_VALID) {
    Owned<BIO> mem(BIO_new(BIO_s_mem()));
    BIO_puts(mem.get(), " (valid from ");
    ASN1_TIME_print(mem.get(), X509_get0_notBefore(cert));
    BIO_puts(mem.get(), " to ");
    ASN1_TIME_print(mem.get(), X509_get0_notAfter(cert));
    BIO_puts(mem.get(), ")");
    char* text = nullptr;
    const long n = BIO_get_mem_data(mem.get(), &text);  // NOLINT(google-runtime-int)
    why.append(text, static_cast<std::size_t>(n));
  }
  ERR_clear_error();
  fail("identity certificate", f.certificate,
       "does not verify against the CA '" + f.ca + "': " + why);
}

void verify_key(const SecurityFiles& f, X509* cert) {
  Owned<BIO> bio = open_file("private key", f.private_key);
  Owned<EVP_PKEY> key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
  if (!key) fail("private key", f.private_key, "is not a PEM private key: " + openssl_error());
  if (X509_check_private_key(cert, key.get()) != 1) {
    ERR_clear_error();
    fail("private key", f.private_key, "is not the key of the certificate '" + f.certificate + "'");
  }
}

// An S/MIME document signed by the CA, as the access control plugin reads it; returns its content.
std::string verify_signed_document(const std::string& what, const std::string& path, X509* ca) {
  Owned<BIO> bio = open_file(what, path);
  BIO* content_raw = nullptr;
  Owned<PKCS7> p7(SMIME_read_PKCS7(bio.get(), &content_raw));
  Owned<BIO> content(content_raw);
  if (!p7) fail(what, path, "is not an S/MIME signed document: " + openssl_error());
  Owned<X509_STORE> store = store_of(ca);
  Owned<BIO> out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content.get(), out.get(), PKCS7_TEXT) != 1) {
    fail(what, path, "is not signed by the CA, or was altered after signing: " + openssl_error());
  }
  char* text = nullptr;
  const long n = BIO_get_mem_data(out.get(), &text);  // NOLINT(google-runtime-int)
  return std::string(text, static_cast<std::size_t>(n));
}

// The certificate's subject as the access control plugin compares it with a grant's
// <subject_name>: RFC 2253 ("O=mpog,CN=car0-planner").
std::string rfc2253_subject(X509* cert) {
  Owned<BIO> mem(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(mem.get(), X509_get_subject_name(cert), 0, XN_FLAG_RFC2253);
  char* text = nullptr;
  const long n = BIO_get_mem_data(mem.get(), &text);  // NOLINT(google-runtime-int)
  return std::string(text, static_cast<std::size_t>(n));
}

}  // namespace

void check_security_files(const SecurityFiles& f) {
  ERR_clear_error();
  Owned<X509> ca = read_certificate("CA certificate", f.ca);
  Owned<X509> cert = read_certificate("identity certificate", f.certificate);
  verify_certificate(f, ca.get(), cert.get());
  verify_key(f, cert.get());
  verify_signed_document("governance", f.governance, ca.get());
  const std::string permissions = verify_signed_document("permissions", f.permissions, ca.get());
  const std::string subject = rfc2253_subject(cert.get());
  if (permissions.find("<subject_name>" + subject + "</subject_name>") == std::string::npos) {
    fail("permissions", f.permissions,
         "grant nothing to '" + subject + "', the subject of the certificate '" + f.certificate +
             "' (another identity's permissions?)");
  }
}

}  // namespace mpog::dds

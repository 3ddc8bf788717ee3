// csc-teleop — why DDS-Security credentials were refused, for the Fast DDS backend.
//
// Fast DDS 2.9 (Debian's build) returns a null participant when its security plugins refuse
// the credentials and logs nothing about the cause (the plugins' reasons are info-level
// messages, compiled out). After such a refusal this repeats the checks the builtin plugins
// make, with the same OpenSSL, so that the node can say which file is wrong and why.
#include "transport/fastdds/fastdds_qos.hpp"

#include <ctime>
#include <memory>
#include <string>

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <openssl/x509v3.h>

namespace csc::transport::fastdds_detail {

namespace {

struct Free {
  void operator()(BIO* p) const noexcept { BIO_free_all(p); }
  void operator()(X509* p) const noexcept { X509_free(p); }
  void operator()(X509_STORE* p) const noexcept { X509_STORE_free(p); }
  void operator()(X509_STORE_CTX* p) const noexcept { X509_STORE_CTX_free(p); }
  void operator()(EVP_PKEY* p) const noexcept { EVP_PKEY_free(p); }
  void operator()(PKCS7* p) const noexcept { PKCS7_free(p); }
};
template <typename T>
using Ptr = std::unique_ptr<T, Free>;

std::string openssl_error() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "unknown OpenSSL error";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  return buf;
}

Ptr<X509> read_cert(const std::string& path) {
  Ptr<BIO> b(BIO_new_file(path.c_str(), "r"));
  if (!b) return nullptr;
  return Ptr<X509>(PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr));
}

Ptr<X509_STORE> store_of(X509* ca) {
  Ptr<X509_STORE> s(X509_STORE_new());
  X509_STORE_add_cert(s.get(), ca);
  // The plugins check the signature chain, not an S/MIME key-usage purpose.
  X509_STORE_set_purpose(s.get(), X509_PURPOSE_ANY);
  return s;
}

/// The signed content of an S/MIME document verified against `ca`, or a reason in `why`.
bool verify_smime(const std::string& path, X509* ca, std::string& content, std::string& why) {
  Ptr<BIO> in(BIO_new_file(path.c_str(), "r"));
  if (!in) return why = "cannot be opened", false;
  BIO* detached = nullptr;
  Ptr<PKCS7> p7(SMIME_read_PKCS7(in.get(), &detached));
  Ptr<BIO> data(detached);
  if (!p7) return why = "is not an S/MIME document (" + openssl_error() + ")", false;
  Ptr<X509_STORE> store = store_of(ca);
  Ptr<BIO> out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), data.get(), out.get(), PKCS7_TEXT) != 1)
    return why = "its signature does not verify against permissions_ca (" + openssl_error() +
                 "): changed after signing, or signed by another CA",
           false;
  char* p = nullptr;
  const long n = BIO_get_mem_data(out.get(), &p);
  content.assign(p, static_cast<std::size_t>(n));
  return true;
}

/// Text of the first <tag>...</tag> in `xml`, "" if none.
std::string element(const std::string& xml, const std::string& tag) {
  const auto a = xml.find("<" + tag + ">");
  if (a == std::string::npos) return "";
  const auto from = a + tag.size() + 2;
  const auto b = xml.find("</" + tag + ">", from);
  return b == std::string::npos ? "" : xml.substr(from, b - from);
}

/// "YYYY-MM-DDTHH:MM:SS" (UTC, as scripts/security writes it) to a time_t; false otherwise.
bool parse_utc(const std::string& text, std::time_t& out) {
  std::tm tm{};
  const char* end = strptime(text.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
  if (end == nullptr) return false;
  out = timegm(&tm);
  return true;
}

}  // namespace

std::string diagnose_security(const SecuritySettings& s) {
  ERR_clear_error();
  Ptr<X509> id_ca = read_cert(s.identity_ca);
  if (!id_ca) return "identity_ca " + s.identity_ca + " is not a PEM certificate";
  Ptr<X509> cert = read_cert(s.certificate);
  if (!cert) return "certificate " + s.certificate + " is not a PEM certificate";
  {
    Ptr<X509_STORE> store = store_of(id_ca.get());
    Ptr<X509_STORE_CTX> ctx(X509_STORE_CTX_new());
    X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr);
    if (X509_verify_cert(ctx.get()) != 1)
      return "certificate " + s.certificate + " does not verify against identity_ca " + s.identity_ca + ": " +
             X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get()));
  }
  {
    Ptr<BIO> b(BIO_new_file(s.private_key.c_str(), "r"));
    Ptr<EVP_PKEY> key(b ? PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr) : nullptr);
    if (!key) return "private_key " + s.private_key + " is not a PEM private key";
    if (X509_check_private_key(cert.get(), key.get()) != 1)
      return "private_key " + s.private_key + " is not the key of certificate " + s.certificate;
  }
  Ptr<X509> perm_ca = read_cert(s.permissions_ca);
  if (!perm_ca) return "permissions_ca " + s.permissions_ca + " is not a PEM certificate";
  std::string content, why;
  if (!verify_smime(s.governance, perm_ca.get(), content, why)) return "governance " + s.governance + ": " + why;
  if (!verify_smime(s.permissions, perm_ca.get(), content, why)) return "permissions " + s.permissions + ": " + why;
  const std::string nb = element(content, "not_before"), na = element(content, "not_after");
  std::time_t t_nb = 0, t_na = 0;
  const std::time_t now = std::time(nullptr);
  if (parse_utc(na, t_na) && now > t_na)
    return "permissions " + s.permissions + ": its validity ended at " + na + " UTC (expired)";
  if (parse_utc(nb, t_nb) && now < t_nb)
    return "permissions " + s.permissions + ": its validity starts at " + nb + " UTC (not yet valid)";
  return "";
}

}  // namespace csc::transport::fastdds_detail
